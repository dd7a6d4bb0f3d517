//! Solids and bodies in a tank: still water stays still around a fixed
//! solid, a box floats at its Archimedes draft, a neutrally buoyant body
//! stays where it is put.

use picin::scene::Scene;
use picin::sim::Simulation;

fn tank(extra: &str, t_end: f64) -> Scene {
    Scene::from_json(&format!(
        r#"{{"simulation": {{"dimension": 2, "dx": 0.02, "t_end": {t_end}, "transfer": "flip", "seed": 3}},
            "domain": {{"min": [0, 0], "max": [1.0, 0.8]}},
            "fluid": {{"region": [{{"box": {{"min": [0, 0], "max": [1.0, 0.4]}}}}]}},
            "output": {{"interval": 0.05}}
            {extra}}}"#
    ))
    .unwrap()
}

fn column(d: &[(String, f64)], name: &str) -> f64 {
    d.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no column {name}")).1
}

#[test]
fn floating_box_settles_at_its_draft() {
    for density in [300.0, 500.0, 800.0] {
        // Box of height 0.2 placed with its bottom at the still level.
        let s = tank(&format!(r#", "body": [{{"name": "b", "box": {{"size": [0.3, 0.2]}}, "center": [0.5, 0.5], "density": {density}, "dofs": ["z"]}}]"#), 4.0);
        let mut sim = Simulation::<2>::new(&s, 2).unwrap();
        let mut zs = Vec::new();
        let mut t = 0.0;
        while t < 4.0 - 1e-9 {
            t += 0.05;
            sim.advance_to(t).unwrap();
            let d = sim.diagnostics();
            if std::env::var("DEBUG_BODY").is_ok() { println!("t {t:.2} z {:.4} vz {:.4} fz {:.1} vol {:.4}", column(&d, "b.z"), column(&d, "b.vz"), column(&d, "b.fz"), column(&d, "fluid.volume")); }
            zs.push(column(&d, "b.z"));
        }
        let tail = &zs[zs.len() - 20..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        // The water rises by the displaced volume over the tank's width.
        let draft = 0.2 * density / 1000.0;
        let level = 0.4 + 0.3 * draft / 1.0;
        let expected = level - draft + 0.1;
        println!("density {density}: centre {mean:.4} expected {expected:.4} (error {:.2} cells)", (mean - expected) / 0.02);
        assert!((mean - expected).abs() < 0.5 * 0.02, "density {density}: {mean} vs {expected}");
    }
}

#[test]
#[ignore]
fn debug_volume() {
    let extra = std::env::var("EXTRA").unwrap_or_default();
    let s = tank(&extra, 2.0);
    let mut sim = Simulation::<2>::new(&s, 2).unwrap();
    for k in 1..=10 {
        sim.advance_to(0.2 * k as f64).unwrap();
        let d = sim.diagnostics();
        let p = &sim.particles().pos;
        let inside = p.iter().filter(|x| x[0] > 0.35 && x[0] < 0.65 && x[1] > 0.0 && x[1] < 0.8).count();
        let zmax = p.iter().filter(|x| x[0] < 0.2).map(|x| x[1]).fold(0.0, f64::max);
        println!("t {:.1} vol {:.4} n {} near-body {} level-left {:.4} {:?}", sim.time(), column(&d, "fluid.volume"), p.len(), inside, zmax, d.iter().skip(3).take(4).collect::<Vec<_>>());
    }
}
