//! Same scene and seed give bit-identical particles on 1 or 2 threads, for
//! every transfer scheme and both pressure solvers, with and without the
//! volume correction.

use picin::scene::Scene;
use picin::sim::Simulation;

fn scene(dimension: usize, transfer: &str, solver: &str, volume_correction: bool) -> Scene {
    let (min, max, column) = if dimension == 2 { ("[0, 0]", "[0.6, 0.3]", "[0.2, 0.25]") } else { ("[0, 0, 0]", "[0.3, 0.1, 0.2]", "[0.1, 0.1, 0.15]") };
    let min_c = min;
    Scene::from_json(&format!(
        r#"{{"simulation": {{"dimension": {dimension}, "dx": 0.02, "t_end": 0.1, "transfer": "{transfer}", "pressure_solver": "{solver}", "seed": 11, "volume_correction": {volume_correction}}},
            "domain": {{"min": {min}, "max": {max}}},
            "fluid": {{"region": [{{"box": {{"min": {min_c}, "max": {column}}}}}]}}}}"#
    ))
    .unwrap()
}

fn positions<const D: usize>(scene: &Scene, threads: usize) -> Vec<f64> {
    let mut sim = Simulation::<D>::new(scene, threads).unwrap();
    sim.advance_to(0.1).unwrap();
    sim.particles().pos.iter().chain(sim.particles().vel.iter()).flat_map(|x| x.iter().copied()).collect()
}

#[test]
fn bit_identical_on_one_and_two_threads_2d() {
    for transfer in ["flip", "pic", "apic"] {
        for solver in ["cholesky", "pcg", "multigrid"] {
            for vc in [false, true] {
                let s = scene(2, transfer, solver, vc);
                let (a, b) = (positions::<2>(&s, 1), positions::<2>(&s, 2));
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{transfer} {solver} volume_correction {vc}");
            }
        }
    }
}

#[test]
fn bit_identical_on_one_and_two_threads_3d() {
    for solver in ["pcg", "multigrid"] {
        for vc in [false, true] {
            let s = scene(3, "flip", solver, vc);
            let (a, b) = (positions::<3>(&s, 1), positions::<3>(&s, 2));
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{solver} volume_correction {vc}");
        }
    }
}

/// The same with viscosity, a fixed solid and a body sliding on it with friction.
#[test]
fn bit_identical_with_viscosity_and_a_sliding_body_2d() {
    let s = Scene::from_json(
        r#"{"simulation": {"dimension": 2, "dx": 0.02, "t_end": 0.1, "seed": 3},
            "domain": {"min": [0, 0], "max": [0.6, 0.3]},
            "fluid": {"viscosity": 1e-3, "region": [{"box": {"min": [0, 0.04], "max": [0.2, 0.25]}}]},
            "solid": [{"name": "bed", "box": {"min": [0, 0], "max": [0.6, 0.04]}}],
            "body": [{"name": "block", "box": {"size": [0.06, 0.04]}, "center": [0.3, 0.06], "density": 2000, "dofs": ["x"],
                      "force": [30, 0], "friction": {"against": "bed", "static": 0.5, "dynamic": 0.3}}]}"#,
    )
    .unwrap();
    let (a, b) = (positions::<2>(&s, 1), positions::<2>(&s, 2));
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}
