//! A 3D run of a 2D scene extruded over two cells across the tank (free-slip
//! side walls) must tell the same story as the 2D run: the 3D code path is
//! the 2D one with one more axis, not a separate solver.

use picin::scene::Scene;
use picin::sim::Simulation;

fn dam_break(dimension: usize, solver: &str) -> Scene {
    let (min, max, column) = if dimension == 2 { ("[0, 0]", "[0.8, 0.4]", "[0.2, 0.3]") } else { ("[0, 0, 0]", "[0.8, 0.04, 0.4]", "[0.2, 0.04, 0.3]") };
    let min_c = if dimension == 2 { "[0, 0]" } else { "[0, 0, 0]" };
    Scene::from_json(&format!(
        r#"{{"simulation": {{"dimension": {dimension}, "dx": 0.02, "t_end": 0.3, "pressure_solver": "{solver}"}},
            "domain": {{"min": {min}, "max": {max}}},
            "fluid": {{"region": [{{"box": {{"min": {min_c}, "max": {column}}}}}]}}}}"#
    ))
    .unwrap()
}

fn summary<const D: usize>(scene: &Scene, width: f64) -> (f64, f64, f64) {
    let mut sim = Simulation::<D>::new(scene, 0).unwrap();
    sim.advance_to(0.3).unwrap();
    let d: std::collections::HashMap<String, f64> = sim.diagnostics().into_iter().collect();
    (d["fluid.x_max"], d["fluid.kinetic_energy"] / width, d["fluid.volume"] / width)
}

#[test]
fn extruded_3d_run_matches_2d_run() {
    let (x2, k2, v2) = summary::<2>(&dam_break(2, "cholesky"), 1.0);
    for solver in ["cholesky", "pcg", "multigrid"] {
        let (x3, k3, v3) = summary::<3>(&dam_break(3, solver), 0.04);
        eprintln!("2D: front {x2:.4} m, KE {k2:.3} J/m, volume {v2:.5} m^2; 3D ({solver}): front {x3:.4}, KE {k3:.3}, volume {v3:.5}");
        assert!((x3 - x2).abs() < 0.02 * x2, "front {x3} vs {x2}");
        assert!((k3 - k2).abs() < 0.05 * k2, "kinetic energy {k3} vs {k2}");
        assert!((v3 - v2).abs() < 0.01 * v2, "volume {v3} vs {v2}");
    }
}
