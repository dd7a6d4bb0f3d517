//! Solids and bodies in a tank: still water stays still around fixed
//! solids, a fixed body feels the Archimedes force, a box floats at its
//! draft (within half a cell; measured 0.09 to 0.23 cells deep).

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
        // Box of height 0.2 placed one cell above its draft.
        let draft = 0.2 * density / 1000.0;
        let start = 0.4 + 0.1 - draft + 0.02;
        let s =
            tank(&format!(r#", "body": [{{"name": "b", "box": {{"size": [0.3, 0.2]}}, "center": [0.5, {start}], "density": {density}, "dofs": ["z"]}}]"#), 4.0);
        let mut sim = Simulation::<2>::new(&s, 2).unwrap();
        let water = column(&sim.diagnostics(), "fluid.volume");
        let mut zs = Vec::new();
        let mut t = 0.0;
        while t < 4.0 - 1e-9 {
            t += 0.05;
            sim.advance_to(t).unwrap();
            let d = sim.diagnostics();
            if std::env::var("DEBUG_BODY").is_ok() {
                println!("t {t:.2} z {:.4} vz {:.4} fz {:.1} vol {:.4}", column(&d, "b.z"), column(&d, "b.vz"), column(&d, "b.fz"), column(&d, "fluid.volume"));
            }
            zs.push(column(&d, "b.z"));
        }
        let tail = &zs[zs.len() - 20..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        // The still level: the water plus the displaced volume, over the tank's width.
        let level = (water + 0.3 * draft) / 1.0;
        let expected = level - draft + 0.1;
        println!("density {density}: centre {mean:.4} expected {expected:.4} (error {:.2} cells)", (mean - expected) / 0.02);
        assert!((mean - expected).abs() < 0.5 * 0.02, "density {density}: {mean} vs {expected}");
    }
}

/// Still water around fixed solids stays still: no water drains into a
/// solid, none leaks out of the tank past one that touches a wall, and the
/// corners and flat faces of the cut stir nothing.
#[test]
fn still_water_stays_still_around_fixed_solids() {
    for solid in [
        r#"{"name": "s", "box": {"min": [0.35, 0.0], "max": [0.65, 0.2]}}"#,
        r#"{"name": "s", "box": {"min": [0.35, 0.1], "max": [0.65, 0.2]}}"#,
        r#"{"name": "s", "polygon": [[0.3, 0.0], [0.7, 0.0], [0.6, 0.25], [0.4, 0.25]]}"#,
    ] {
        let s = tank(&format!(r#", "solid": [{solid}]"#), 2.0);
        let mut sim = Simulation::<2>::new(&s, 2).unwrap();
        let v0 = column(&sim.diagnostics(), "fluid.volume");
        sim.advance_to(2.0).unwrap();
        let d = sim.diagnostics();
        let drift = (column(&d, "fluid.volume") - v0).abs() / v0;
        let speed = sim.particles().vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
        println!("{solid}: volume drift {drift:.2e}, largest speed {speed:.3e} m/s");
        // Measured 1e-15 and 6e-15 m/s with the carried surface (rust/src/levelset.rs);
        // with the particles' own surface 0.15% and 0.3% of sqrt(g h), bounded at 0.5% and 5%.
        assert!(drift < 1e-9, "{solid}: volume drift {drift}");
        assert!(speed < 1e-9 * (9.81f64 * 0.4).sqrt(), "{solid}: speed {speed}");
    }
}

/// A fixed body in still water feels the Archimedes force, from the
/// cut-cell pressure integral.
#[test]
fn fixed_body_feels_archimedes() {
    let s = tank(r#", "body": [{"name": "b", "box": {"size": [0.3, 0.2]}, "center": [0.5, 0.2], "density": 300, "dofs": []}]"#, 0.5);
    let mut sim = Simulation::<2>::new(&s, 2).unwrap();
    sim.advance_to(0.5).unwrap();
    let d = sim.diagnostics();
    let archimedes = 1000.0 * 9.81 * 0.3 * 0.2;
    let (fx, fz) = (column(&d, "b.fx"), column(&d, "b.fz"));
    println!("fixed body: fz {fz:.2} N/m vs {archimedes:.2}, fx {fx:.2e}");
    assert!((fz - archimedes).abs() < 0.02 * archimedes, "{fz} vs {archimedes}");
    assert!(fx.abs() < 0.01 * archimedes, "{fx}");
}

/// Run a 2D body scene to `t_end`: the body's height and speed at the end, or the error.
fn run_body(body: &str, t_end: f64) -> Result<(f64, f64), String> {
    let s = tank(&format!(r#", "body": [{body}]"#), t_end);
    let mut sim = Simulation::<2>::new(&s, 2).map_err(|e| e.to_string())?;
    sim.advance_to(t_end).map_err(|e| e.to_string())?;
    let d = sim.diagnostics();
    Ok((column(&d, "b.z"), column(&d, "b.vz").abs()))
}

/// Density ratios 0.01 and 20 are both stable with the implicit coupling:
/// the light body floats, the heavy one comes to rest on the floor without
/// passing through it.
#[test]
fn light_and_heavy_bodies_are_stable() {
    let body = |density: f64| format!(r#"{{"name": "b", "box": {{"size": [0.2, 0.1]}}, "center": [0.5, 0.3], "density": {density}, "dofs": ["x", "z"]}}"#);
    let (z, _) = run_body(&body(10.0), 1.5).unwrap();
    println!("density 10: centre {z:.4} (floats with its centre above 0.4)");
    assert!(z > 0.4 && z < 0.5, "{z}");
    let (z, v) = run_body(&body(20000.0), 1.5).unwrap();
    println!("density 20000: centre {z:.4} m, speed {v:.2e} m/s (rests on the floor at 0.05)");
    assert!((z - 0.05).abs() < 0.5 * 0.02 && v < 1e-3, "{z} {v}");
}

/// The paper's explicit scheme scales the fluid's impulse by rho_f / rho_s:
/// fine for a heavy body sinking, lost at once for one of density ratio
/// 0.01 (it also goes unstable when a heavy body lands on the floor, which the
/// implicit coupling handles).
#[test]
fn explicit_scheme_loses_light_bodies() {
    let body = |density: f64| {
        format!(r#"{{"name": "b", "box": {{"size": [0.2, 0.1]}}, "center": [0.5, 0.3], "density": {density}, "dofs": ["x", "z"], "coupling": "explicit"}}"#)
    };
    let e = run_body(&body(10.0), 1.0).unwrap_err();
    println!("explicit, density 10: {e}");
    assert!(e.contains("unstable"), "{e}");
    // Sinking through the water, before it reaches the floor.
    let (z, v) = run_body(&body(2000.0), 0.2).unwrap();
    println!("explicit, density 2000: centre {z:.4} m, sinking at {v:.3} m/s");
    assert!(z < 0.3 && v > 0.0 && v < 2.0, "{z} {v}");
}

/// Bodies do not pass through each other: a heavy circle dropped onto
/// another that rests on the floor (both free only along z, so it cannot
/// roll off) comes to rest on it.
#[test]
fn bodies_do_not_pass_through_each_other() {
    let s = tank(
        r#", "body": [{"name": "lower", "circle": {"radius": 0.08}, "center": [0.5, 0.1], "density": 3000, "dofs": ["z"]},
                      {"name": "upper", "circle": {"radius": 0.08}, "center": [0.5, 0.6], "density": 3000, "dofs": ["z"]}]"#,
        1.5,
    );
    let mut sim = Simulation::<2>::new(&s, 2).unwrap();
    let mut closest = f64::INFINITY;
    let mut t = 0.0;
    while t < 1.5 - 1e-9 {
        t += 0.05;
        sim.advance_to(t).unwrap();
        let d = sim.diagnostics();
        let gap = (column(&d, "upper.x") - column(&d, "lower.x")).hypot(column(&d, "upper.z") - column(&d, "lower.z")) - 0.16;
        closest = closest.min(gap);
    }
    let d = sim.diagnostics();
    println!("closest approach of the two circles: {:+.3} cells; upper at z = {:.3} m", closest / 0.02, column(&d, "upper.z"));
    // The contact band lets them touch to within a quarter cell, not overlap by more.
    assert!(closest > -0.25 * 0.02, "{closest}");
    let stacked = column(&d, "upper.z") - column(&d, "lower.z");
    assert!((stacked - 0.16).abs() < 0.25 * 0.02, "the upper circle ended {stacked} m above the lower one");
}
