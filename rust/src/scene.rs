//! The scene (README.md "Scene keys"; `docs/SCENE_FORMAT.md`): checked once,
//! here, key by key ([`resolve`], in `check`), whether it comes from the
//! Python loader (the TOML tree, `--set` applied), as JSON or built directly
//! in Rust, and then held as the typed [`Scene`] the solver is built from.

use serde::{Deserialize, Serialize};

mod check;

pub use check::{
    Raw, TableKind, ABSORBER_KEYS, BALL_KEYS, BODY_BOX_KEYS, BODY_KEYS, CORNER_BOX_KEYS, DOMAIN_KEYS, FLUID_KEYS, FRICTION_KEYS, GAUGE_KEYS, OUTPUT_KEYS,
    PADDLE_KEYS, PROBE_KEYS, REGION_KEYS, SCENE_TABLES, SECTIONS, SIMULATION_KEYS, SOLID_KEYS, WAVE_KEYS,
};

/// Largest grid the solver accepts, cells.
pub const MAX_CELLS: f64 = 5.0e7;
/// Most cells along one axis.
pub const MAX_CELLS_PER_AXIS: usize = 4096;
/// Largest `simulation.cfl`: above it a step carries particles over more than
/// a cell, which is not validated (a dam break's lowest mean height is 1.04 of
/// the rest state's at 1 and 2, 0.73 at 5: `cases/stiff/cfl_1.toml`).
pub const MAX_CFL: f64 = 1.0;

/// Cells along each axis of the domain `lo`..`hi` at cell size `dx`: the
/// length over `dx`, rounded (half away from zero), as the simulation's grid has it.
pub fn cells_per_axis(lo: &[f64], hi: &[f64], dx: f64) -> Vec<usize> {
    lo.iter().zip(hi).map(|(l, h)| ((h - l) / dx).round().max(0.0) as usize).collect()
}

/// Check a scene as written (the TOML tree, `--set` applied) and fill in
/// every default: the resolved scene, as it is written out and read back, and
/// the typed scene the solver is built from.
pub fn resolve(raw: &Raw) -> Result<(Raw, Scene), SceneError> {
    let resolved = check::resolve(raw)?;
    let scene: Scene = serde_json::from_value(resolved.to_json()).map_err(|e| SceneError::Parse(e.to_string()))?;
    scene.check_waves_and_run_length()?;
    Ok((resolved, scene))
}

/// The defaults of a scene of `dimension` 2 or 3: the resolved sections
/// `simulation` (less its required keys), `domain` (`gravity`), `fluid`
/// (`density`, `viscosity`) and `output`.
pub fn defaults(dimension: usize) -> Result<Raw, SceneError> {
    let d = dimension;
    let unit = |x: f64| Raw::Array(vec![Raw::Float(x); d]);
    let minimal = Raw::Table(vec![
        ("simulation".into(), Raw::Table(vec![("dimension".into(), Raw::Int(d as i128)), ("dx".into(), Raw::Float(0.5)), ("t_end".into(), Raw::Float(1.0))])),
        ("domain".into(), Raw::Table(vec![("min".into(), unit(0.0)), ("max".into(), unit(1.0))])),
    ]);
    let (resolved, _) = resolve(&minimal)?;
    let Raw::Table(sections) = resolved else { unreachable!("a resolved scene is a table") };
    let keep = |name: &str, drop: &[&str]| -> (String, Raw) {
        let table = sections.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone()).unwrap_or(Raw::Table(Vec::new()));
        let Raw::Table(t) = table else { unreachable!("a section is a table") };
        (name.to_string(), Raw::Table(t.into_iter().filter(|(k, _)| !drop.contains(&k.as_str())).collect()))
    };
    Ok(Raw::Table(vec![keep("simulation", &["dimension", "dx", "t_end"]), keep("domain", &["min", "max"]), keep("fluid", &["region"]), keep("output", &[])]))
}

// What a paddle's `wave` resolves to is the wavemaker's own.
pub use crate::waves::{SeaSpec, WaveKind};

/// Everything wrong with a scene that the core can detect.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The JSON does not have the scene's shape.
    #[error("scene: {0}")]
    Parse(String),
    /// A value is out of range; the key path names it.
    #[error("{key}: {problem}")]
    Invalid {
        /// Dotted key path, e.g. `simulation.dx`.
        key: String,
        /// What is wrong with it.
        problem: String,
    },
}

fn invalid(key: impl Into<String>, problem: impl Into<String>) -> SceneError {
    SceneError::Invalid { key: key.into(), problem: problem.into() }
}

/// How particle velocities reach the grid and back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    /// FLIP/PIC blend with `flip_ratio` (Brackbill & Ruppel 1986).
    Flip,
    /// Plain PIC (Harlow 1955).
    Pic,
    /// Affine PIC (Jiang et al. 2015).
    Apic,
}

/// Which linear solver the pressure projection uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureSolverKind {
    /// Sparse Cholesky for small systems, multigrid-preconditioned CG for large ones.
    Auto,
    /// faer's supernodal sparse Cholesky.
    Cholesky,
    /// Conjugate gradients preconditioned by modified incomplete Cholesky.
    Pcg,
    /// Conjugate gradients preconditioned by a multigrid V-cycle.
    Multigrid,
}

/// `[simulation]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// 2 or 3.
    pub dimension: usize,
    /// Cell size, m.
    pub dx: f64,
    /// Simulated time, s.
    pub t_end: f64,
    /// CFL number of the adaptive step.
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Transfer scheme.
    #[serde(default = "default_transfer")]
    pub transfer: Transfer,
    /// FLIP fraction of the FLIP/PIC blend.
    #[serde(default = "default_flip_ratio")]
    pub flip_ratio: f64,
    /// Particles per cell, a perfect square (2D) or cube (3D); 0 = default.
    #[serde(default)]
    pub particles_per_cell: usize,
    /// Jitter seed.
    #[serde(default)]
    pub seed: u64,
    /// Pressure solver.
    #[serde(default = "default_solver")]
    pub pressure_solver: PressureSolverKind,
    /// Relative residual at which PCG stops.
    #[serde(default = "default_tolerance")]
    pub pressure_tolerance: f64,
    /// Spread compressed particles back to rest density each step
    /// (`density.rs`, Kugelstadt et al. 2019).
    #[serde(default = "default_volume_correction")]
    pub volume_correction: bool,
    /// Volume-fraction band within which the particles leave the carried
    /// surface level set where it is (`levelset.rs`); 0 reads the surface
    /// from the particles alone each step.
    #[serde(default = "default_surface_band")]
    pub surface_band: f64,
    /// How the carried surface level set is backtraced each step.
    #[serde(default)]
    pub surface_backtrace: SurfaceBacktrace,
    /// Whether `flip_ratio` blends once a step or once per CFL step's worth of time.
    #[serde(default)]
    pub pic_share: PicShare,
    /// How far the particles move in a step against how long the kick acts.
    #[serde(default)]
    pub integrator: Integrator,
}

/// The time integrator of the particles' motion (`sim/simulation/time_step.rs`, `drift_for`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// The particles move over each step's own length, as the kick acts.
    SymplecticEuler,
    /// The particles move over the mean of the last step and this one.
    #[default]
    Leapfrog,
}

/// Interpolation of the carried surface's semi-Lagrangian backtrace (`levelset.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceBacktrace {
    /// Multilinear: diffuses the surface by about `u dt (dx - u dt) / 2` a step.
    Linear,
    /// Catmull-Rom clamped to the cells around the point, within 2.5 cells of the surface.
    #[default]
    Cubic,
}

/// How often PIC's share of the FLIP/PIC blend is applied.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PicShare {
    /// `flip_ratio` every step, whatever its length.
    PerStep,
    /// `flip_ratio` per CFL step: a shorter step blends `flip_ratio^(dt / cfl_step)`.
    #[default]
    PerCflStep,
}

fn default_cfl() -> f64 {
    0.5
}
fn default_transfer() -> Transfer {
    Transfer::Flip
}
fn default_flip_ratio() -> f64 {
    0.97
}
fn default_solver() -> PressureSolverKind {
    PressureSolverKind::Auto
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_volume_correction() -> bool {
    // Off: fluid/density.rs says why.
    false
}

/// The seeding's jitter moves a surface cell's particle fraction by up to
/// about 0.15: the band must hold that (at 0.15 one of four seeds of
/// `cases/hydrostatic.toml` still stirs the water to 1e-10 of its potential
/// energy; at 0.17 none does). A wider band holds a moving surface where the
/// particles have left it, a lag that feeds the wave: 40 s of sloshing
/// (`cases/stiff/long_sloshing.toml`) peaks at 1.011 of its initial energy at
/// 0.2 and 1.019 at 0.3, never above 1 at 0.17 (BENCHMARKS.md).
pub const DEFAULT_SURFACE_BAND: f64 = 0.17;

fn default_surface_band() -> f64 {
    DEFAULT_SURFACE_BAND
}

/// `[domain]`: the tank, closed free-slip walls on every side.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Gravity, m/s^2; default `-9.81` along the last axis.
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
}

/// An axis-aligned box.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Lower corner.
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
}

/// One `[[fluid.region]]`: a box, or (2D) a polygon.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Box region.
    #[serde(default, rename = "box")]
    pub box_: Option<BoxShape>,
    /// Polygon region, 2D only, vertices `[x, z]`.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
}

/// `[fluid]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSection {
    /// kg/m^3.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Kinematic viscosity, m^2/s; 0 = inviscid.
    #[serde(default)]
    pub viscosity: f64,
    /// Initial water.
    #[serde(default)]
    pub region: Vec<Region>,
}

fn default_density() -> f64 {
    1000.0
}

impl Default for FluidSection {
    fn default() -> Self {
        FluidSection { density: default_density(), viscosity: 0.0, region: Vec::new() }
    }
}

/// Geometry of a `[[solid]]`: a box, a 2D polygon or a 3D STL mesh, in world coordinates.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Solid {
    /// Name, used by `body.friction.against`.
    pub name: String,
    /// Axis-aligned box.
    #[serde(default, rename = "box")]
    pub box_: Option<BoxShape>,
    /// 2D polygon, vertices `[x, z]`, counter-clockwise.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
    /// 3D triangle mesh (STL), absolute path (the loader resolves it).
    #[serde(default)]
    pub mesh: Option<String>,
    /// Point about which the fluid's moment on the solid is reported, world
    /// coordinates, m; `None`: the centroid of the solid as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_about: Option<Vec<f64>>,
}

/// Kind of wave paddle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PaddleKind {
    /// A vertical wall translating along x.
    Piston,
    /// A wall rotating about a horizontal hinge at `hinge_z`.
    Flap,
}

/// Shape of a sea-state spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpectrumKind {
    /// JONSWAP (Hasselmann et al. 1973), peak enhancement `gamma`.
    Jonswap,
    /// Pierson & Moskowitz (1964): JONSWAP with gamma = 1.
    PiersonMoskowitz,
}

/// The wave asked of a paddle, as the scene gives it: a regular wave (`height`,
/// `period`), an irregular sea from a spectrum (`spectrum`, `hs`, `tp`, ...) or a
/// solitary wave (`solitary = true`, `height`). [`WaveSpec::resolve`] says which
/// and fills in the defaults. Keys left out are not written back, so a regular
/// wave serialises as it always has.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaveSpec {
    /// Regular: wave height (crest to trough), m. Solitary: crest above still water, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    /// Regular: period, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
    /// Irregular: the spectrum's shape.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<SpectrumKind>,
    /// Irregular: significant wave height Hm0 = 4 sqrt(m0), m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hs: Option<f64>,
    /// Irregular: peak period, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tp: Option<f64>,
    /// JONSWAP peak enhancement factor (default 3.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Irregular: seed of the random phases (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Irregular: number of frequency components (default 200).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub components: Option<usize>,
    /// Irregular: lowest frequency, Hz (default 0.5 / tp).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_min: Option<f64>,
    /// Irregular: highest frequency, Hz (default 3 / tp).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_max: Option<f64>,
    /// A solitary wave of crest `height` (Goring 1978).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub solitary: bool,
    /// Two regular components (`height`, `period` each) in place of `height` and
    /// `period`: a bichromatic wave.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bichromatic: Option<Vec<RegularComponent>>,
    /// Order of the wavemaker theory for a regular or bichromatic wave: 1
    /// (Biesel, the default) or 2 (Schäffer 1996: the paddle's second-order
    /// motion cancels the spurious free second harmonics).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<u32>,
}

/// One component of a bichromatic wave.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegularComponent {
    /// Wave height, m.
    pub height: f64,
    /// Period, s.
    pub period: f64,
}

/// Most components an irregular sea may have: each costs a sine per table sample.
pub const MAX_SEA_COMPONENTS: usize = 4096;

impl WaveSpec {
    /// The wave asked for, with defaults; `key` is the table's path
    /// (`paddle.P.wave`), which names the key in an error.
    pub fn resolve(&self, key: &str) -> Result<WaveKind, SceneError> {
        let k = |name: &str| format!("{key}.{name}");
        let sea_keys = [
            ("hs", self.hs.is_some()),
            ("tp", self.tp.is_some()),
            ("gamma", self.gamma.is_some()),
            ("seed", self.seed.is_some()),
            ("components", self.components.is_some()),
            ("f_min", self.f_min.is_some()),
            ("f_max", self.f_max.is_some()),
        ];
        let refuse = |what: &str, present: &[(&str, bool)]| -> Result<(), SceneError> {
            match present.iter().find(|(_, p)| *p) {
                Some((name, _)) => Err(invalid(k(name), format!("is not a key of {what}"))),
                None => Ok(()),
            }
        };
        let order = self.order.unwrap_or(1);
        if !(1..=2).contains(&order) {
            return Err(invalid(k("order"), format!("must be 1 or 2, got {order}")));
        }
        if self.solitary || self.spectrum.is_some() {
            if self.order.is_some_and(|o| o != 1) {
                return Err(invalid(k("order"), "second-order generation is built for a regular or bichromatic wave (`height` and `period`, or `bichromatic`), not for a solitary wave or an irregular sea"));
            }
            refuse("a solitary wave or an irregular sea", &[("bichromatic", self.bichromatic.is_some())])?;
        }
        if self.solitary {
            refuse("a solitary wave", &[("period", self.period.is_some()), ("spectrum", self.spectrum.is_some())])?;
            refuse("a solitary wave", &sea_keys)?;
            let height = self.height.ok_or_else(|| invalid(k("height"), "a solitary wave needs its crest height, m"))?;
            positive(&k("height"), height)?;
            return Ok(WaveKind::Solitary { height });
        }
        if let Some(kind) = self.spectrum {
            refuse("an irregular sea (its height is `hs`, its period `tp`)", &[("height", self.height.is_some()), ("period", self.period.is_some())])?;
            let hs = self.hs.ok_or_else(|| invalid(k("hs"), "an irregular sea needs its significant wave height hs, m"))?;
            let tp = self.tp.ok_or_else(|| invalid(k("tp"), "an irregular sea needs its peak period tp, s"))?;
            non_negative(&k("hs"), hs)?;
            positive(&k("tp"), tp)?;
            let gamma = match (kind, self.gamma) {
                (SpectrumKind::PiersonMoskowitz, Some(_)) => {
                    return Err(invalid(k("gamma"), "only a JONSWAP spectrum has a peak enhancement (Pierson-Moskowitz is gamma = 1)"))
                }
                (SpectrumKind::PiersonMoskowitz, None) => 1.0,
                (SpectrumKind::Jonswap, g) => g.unwrap_or(3.3),
            };
            if !(gamma.is_finite() && gamma >= 1.0) {
                return Err(invalid(k("gamma"), format!("must be a finite number >= 1, got {gamma}")));
            }
            let components = self.components.unwrap_or(200);
            if !(1..=MAX_SEA_COMPONENTS).contains(&components) {
                return Err(invalid(k("components"), format!("must be between 1 and {MAX_SEA_COMPONENTS}, got {components}")));
            }
            let f_min = self.f_min.unwrap_or(0.5 / tp);
            let f_max = self.f_max.unwrap_or(3.0 / tp);
            positive(&k("f_min"), f_min)?;
            positive(&k("f_max"), f_max)?;
            if f_max <= f_min {
                return Err(invalid(k("f_max"), format!("must be above f_min ({f_min} Hz), got {f_max}")));
            }
            let kind = match kind {
                SpectrumKind::Jonswap => crate::waves::Spectrum::Jonswap,
                SpectrumKind::PiersonMoskowitz => crate::waves::Spectrum::PiersonMoskowitz,
            };
            return Ok(WaveKind::Sea(SeaSpec { kind, hs, tp, gamma, seed: self.seed.unwrap_or(0), components, f_min, f_max }));
        }
        refuse("a regular wave (an irregular sea needs `spectrum`)", &sea_keys)?;
        if let Some(list) = &self.bichromatic {
            refuse(
                "a bichromatic wave (each component has its `height` and `period`)",
                &[("height", self.height.is_some()), ("period", self.period.is_some())],
            )?;
            if list.len() != 2 {
                return Err(invalid(k("bichromatic"), format!("needs two components {{ height, period }}, got {}", list.len())));
            }
            for (i, c) in list.iter().enumerate() {
                non_negative(&format!("{key}.bichromatic[{i}].height"), c.height)?;
                positive(&format!("{key}.bichromatic[{i}].period"), c.period)?;
            }
            if list[0].period == list[1].period {
                return Err(invalid(
                    format!("{key}.bichromatic[1].period"),
                    format!("must differ from bichromatic[0].period ({} s); one period is a regular wave", list[0].period),
                ));
            }
            return Ok(WaveKind::Harmonic { components: list.iter().map(|c| (c.height, c.period)).collect(), order });
        }
        match (self.height, self.period) {
            (Some(height), Some(period)) => {
                // 0 is still water (the paddle at rest), so a sweep over heights may start there.
                non_negative(&k("height"), height)?;
                positive(&k("period"), period)?;
                if order == 2 {
                    return Ok(WaveKind::Harmonic { components: vec![(height, period)], order });
                }
                Ok(WaveKind::Regular { height, period })
            }
            _ => Err(invalid(key, "needs `height` and `period` (a regular wave), `bichromatic` (two regular components), `spectrum`, `hs` and `tp` (an irregular sea), or `solitary = true` and `height`")),
        }
    }
}

/// `[[paddle]]`: a moving wall that makes waves.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paddle {
    /// Column-name prefix.
    pub name: String,
    /// Piston or flap.
    pub kind: PaddleKind,
    /// Rest position of the face, m; the water is on its +x side.
    pub x: f64,
    /// Flap hinge height, m; default the tank floor.
    #[serde(default)]
    pub hinge_z: Option<f64>,
    /// Regular wave by linear wavemaker theory.
    #[serde(default)]
    pub wave: Option<WaveSpec>,
    /// Stroke time series, absolute path of a CSV with columns t, displacement (flap: angle).
    #[serde(default)]
    pub stroke: Option<String>,
    /// Smooth start, s.
    #[serde(default)]
    pub ramp: f64,
    /// Active absorption: the face's velocity is corrected by the surface
    /// elevation measured at it, less the target's (`waves.rs`, `Absorption`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub absorption: bool,
}

/// `[[absorber]]`: a damping zone between `x_min` and `x_max`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Absorber {
    /// Start of the zone, m.
    pub x_min: f64,
    /// End of the zone, m.
    pub x_max: f64,
    /// Damping rate at the far end, 1/s; default from the zone length.
    #[serde(default)]
    pub strength: Option<f64>,
}

/// Body box: its size, centred on the body's centre.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyBox {
    /// Edge lengths.
    pub size: Vec<f64>,
}

/// A circle (2D) or sphere (3D).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ball {
    /// Radius, m.
    pub radius: f64,
}

/// Coulomb friction of a body against a named solid (Rogers et al. 2010).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Name of the solid.
    pub against: String,
    /// Static coefficient.
    #[serde(rename = "static")]
    pub static_: f64,
    /// Dynamic coefficient.
    pub dynamic: f64,
    /// Below this sliding speed friction is static, m/s.
    #[serde(default = "default_threshold_velocity")]
    pub threshold_velocity: f64,
}

fn default_threshold_velocity() -> f64 {
    1e-3
}

/// How a body's motion is coupled to the pressure solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coupling {
    /// The rigid motion coupled into the pressure system (Batty, Bertails &
    /// Bridson 2007): SPD, stable for any density.
    Implicit,
    /// The paper's explicit correction: solve as fluid, scale the impulse by rho_f / rho_s.
    Explicit,
}

/// `[[body]]`: a rigid body, two-way coupled with the fluid.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Column-name prefix.
    pub name: String,
    /// Box shape.
    #[serde(default, rename = "box")]
    pub box_: Option<BodyBox>,
    /// 2D circle.
    #[serde(default)]
    pub circle: Option<Ball>,
    /// 3D sphere.
    #[serde(default)]
    pub sphere: Option<Ball>,
    /// 2D polygon, vertices `[x, z]`; its centroid is moved to `center`.
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
    /// 3D mesh (STL), absolute path; its centroid is moved to `center`.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Initial centroid.
    pub center: Vec<f64>,
    /// Density, kg/m^3 (one of density or mass).
    #[serde(default)]
    pub density: Option<f64>,
    /// Mass, kg (per m in 2D).
    #[serde(default)]
    pub mass: Option<f64>,
    /// Initial velocity.
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// Initial angular velocity, rad/s: 2D `[w]` (counter-clockwise in x-z), 3D `[wx, wy, wz]`.
    #[serde(default)]
    pub angular_velocity: Option<Vec<f64>>,
    /// 2D initial rotation, rad.
    #[serde(default)]
    pub angle: f64,
    /// 3D initial orientation, unit quaternion `[w, x, y, z]`.
    #[serde(default)]
    pub orientation: Option<Vec<f64>>,
    /// Free degrees of freedom; default all.
    #[serde(default)]
    pub dofs: Option<Vec<String>>,
    /// Friction against a solid.
    #[serde(default)]
    pub friction: Option<Friction>,
    /// Constant external force on the centroid besides gravity and the fluid, N (per m in 2D).
    #[serde(default)]
    pub force: Option<Vec<f64>>,
    /// Coupling scheme.
    #[serde(default = "default_coupling")]
    pub coupling: Coupling,
}

fn default_coupling() -> Coupling {
    Coupling::Implicit
}

/// `[[gauge]]`: free-surface height at a horizontal position.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gauge {
    /// Column-name prefix.
    pub name: String,
    /// 2D position.
    #[serde(default)]
    pub x: Option<f64>,
    /// 3D position `[x, y]`.
    #[serde(default)]
    pub position: Option<Vec<f64>>,
}

/// `[[probe]]`: pressure at a point.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Column-name prefix.
    pub name: String,
    /// Point.
    pub position: Vec<f64>,
}

/// `[output]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Seconds between output rows; the step lands exactly on them.
    #[serde(default = "default_interval")]
    pub interval: f64,
    /// Write frames (handled by the Python side).
    #[serde(default)]
    pub frames: bool,
    /// Simulated seconds between checkpoints (handled by the Python side,
    /// which asks the core for them); None: no checkpoints.
    #[serde(default)]
    pub checkpoint_interval: Option<f64>,
    /// Newest checkpoints kept.
    #[serde(default = "default_checkpoint_keep")]
    pub checkpoint_keep: usize,
}

fn default_checkpoint_keep() -> usize {
    2
}

fn default_interval() -> f64 {
    0.02
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection { interval: default_interval(), frames: false, checkpoint_interval: None, checkpoint_keep: default_checkpoint_keep() }
    }
}

/// A whole scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scene {
    /// `[simulation]`.
    pub simulation: SimulationSection,
    /// `[domain]`.
    pub domain: DomainSection,
    /// `[fluid]`; may be left out (water's density, inviscid, no region: a dry scene).
    #[serde(default)]
    pub fluid: FluidSection,
    /// `[[solid]]`.
    #[serde(default)]
    pub solid: Vec<Solid>,
    /// `[[paddle]]`.
    #[serde(default)]
    pub paddle: Vec<Paddle>,
    /// `[[absorber]]`.
    #[serde(default)]
    pub absorber: Vec<Absorber>,
    /// `[[body]]`.
    #[serde(default)]
    pub body: Vec<Body>,
    /// `[[gauge]]`.
    #[serde(default)]
    pub gauge: Vec<Gauge>,
    /// `[[probe]]`.
    #[serde(default)]
    pub probe: Vec<Probe>,
    /// `[output]`.
    #[serde(default)]
    pub output: OutputSection,
}

fn positive(key: &str, v: f64) -> Result<(), SceneError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(key, format!("must be a positive finite number, got {v}")));
    }
    Ok(())
}

fn non_negative(key: &str, v: f64) -> Result<(), SceneError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(invalid(key, format!("must be finite and >= 0, got {v}")));
    }
    Ok(())
}

/// Output rows a run may write: 1e7 rows of ten columns are about 1 GB of CSV,
/// and the rows are also held in memory.
pub const MAX_ROWS: f64 = 1e7;
/// Steps a run may take: at 0.1 ms a step (a small 2D grid), 1e9 steps are
/// more than a day; a scene that needs more will not end in any useful time.
pub const MAX_STEPS: f64 = 1e9;
/// Particles a scene may seed: about 200 bytes each with the solver's
/// per-particle arrays, so 1e8 take about 20 GB.
pub const MAX_PARTICLES: f64 = 1e8;
/// The shortest output interval, as a fraction of the CFL step at the
/// fastest speed a scene is sure to reach: below it every row cuts a step
/// short and adds nothing.
pub const MIN_INTERVAL_OF_STEP: f64 = 0.01;
/// Below this `simulation.cfl`, the step-count limit names `simulation.cfl`
/// rather than `simulation.t_end`: 50 times the default's steps.
const MIN_SENSIBLE_CFL: f64 = 0.01;

/// A number as a message shows it: plain when moderate, in exponent form when not.
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl Scene {
    /// Parse and check a scene given as JSON.
    pub fn from_json(text: &str) -> Result<Scene, SceneError> {
        let json: serde_json::Value = serde_json::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        resolve(&Raw::from_json(&json)).map(|(_, scene)| scene)
    }

    /// Particles per cell with the dimension's default filled in.
    pub fn particles_per_cell(&self) -> usize {
        match self.simulation.particles_per_cell {
            0 => 1 << self.simulation.dimension,
            n => n,
        }
    }

    /// Gravity with the default filled in.
    pub fn gravity(&self) -> Vec<f64> {
        self.domain.gravity.clone().unwrap_or_else(|| {
            let mut g = vec![0.0; self.simulation.dimension];
            g[self.simulation.dimension - 1] = -9.81;
            g
        })
    }

    /// Check a typed scene as [`resolve`] checks a scene file: every key,
    /// as if it had been written out.
    pub fn validate(&self) -> Result<(), SceneError> {
        let mut json = serde_json::to_value(self).map_err(|e| SceneError::Parse(e.to_string()))?;
        // The typed scene's zeros stand for keys left out: the dimension's particles per cell, a 3D body's angle.
        if json["simulation"]["particles_per_cell"] == 0 {
            json["simulation"].as_object_mut().map(|s| s.remove("particles_per_cell"));
        }
        if let Some(bodies) = json["body"].as_array_mut() {
            for b in bodies.iter_mut().filter(|b| b["angle"] == 0.0) {
                b.as_object_mut().map(|b| b.remove("angle"));
            }
        }
        resolve(&Raw::from_json(&json)).map(|_| ())
    }

    /// What the key-by-key check leaves to the typed scene: which wave keys go
    /// together ([`WaveSpec::resolve`]), and runs that could not end.
    fn check_waves_and_run_length(&self) -> Result<(), SceneError> {
        for p in &self.paddle {
            let key = format!("paddle.{}", p.name);
            match (&p.wave, &p.stroke) {
                (Some(w), _) => {
                    if let WaveKind::Solitary { .. } = w.resolve(&format!("{key}.wave"))? {
                        if p.ramp != 0.0 {
                            return Err(invalid(
                                format!("{key}.ramp"),
                                format!("a solitary wave starts from rest by itself; leave the ramp at 0, got {}", p.ramp),
                            ));
                        }
                    }
                }
                (None, _) if p.absorption => {
                    return Err(invalid(
                        format!("{key}.absorption"),
                        "needs a `wave`: the target elevation at the paddle comes from it, and a stroke file has none",
                    ));
                }
                (None, _) => {}
            }
        }
        self.validate_run_length()
    }

    /// Runs that could not end, or not in memory, refused up front
    /// (`docs/SCENE_FORMAT.md`, "Limits"): the step, the rows, the steps
    /// and the particles a scene asks for.
    fn validate_run_length(&self) -> Result<(), SceneError> {
        let s = &self.simulation;
        let d = s.dimension;
        // hypot: a gravity of 1e300 squared would overflow.
        let g = self.gravity().iter().fold(0.0f64, |a, &x| a.hypot(x));
        let height = self.domain.max[d - 1] - self.domain.min[d - 1];
        let interval = self.output.interval;
        // The speed the run is sure to see: water falling the tank's height, or a body's start.
        let body_speed = self.body.iter().filter_map(|b| b.velocity.as_ref()).map(|v| v.iter().map(|x| x * x).sum::<f64>().sqrt()).fold(0.0, f64::max);
        let fastest = (2.0 * g * height).sqrt().max(body_speed);
        // The run's health check stops any particle faster than 50 times the tank's
        // free-fall speed; the step follows a body's speed, so a body that starts
        // faster would take steps without end.
        let free_fall = (2.0 * g * height).sqrt() + height / s.t_end;
        let speed_limit = 50.0 * free_fall.max(1.0);
        for b in &self.body {
            let v = b.velocity.as_ref().map_or(0.0, |v| v.iter().map(|x| x * x).sum::<f64>().sqrt());
            if v > speed_limit {
                return Err(invalid(
                    format!("body.{}.velocity", b.name),
                    format!(
                        "{v:.4e} m/s is more than the {speed_limit:.4e} m/s the run allows (50 times the tank's free-fall speed sqrt(2 |g| H) + H / t_end)"
                    ),
                ));
            }
        }
        let gravity_wave = (g * s.dx).sqrt();
        let fast_step = s.cfl * s.dx / (fastest + gravity_wave);
        if fast_step.is_finite() && interval < MIN_INTERVAL_OF_STEP * fast_step {
            return Err(invalid(
                "output.interval",
                format!("{} s is below {MIN_INTERVAL_OF_STEP} of the step the run takes at its fastest ({fast_step:.3e} s = cfl dx / (sqrt(2 |g| H) + sqrt(|g| dx)), water falling the tank's height H): rows that close only cut the steps short", num(interval)),
            ));
        }
        // No step is longer than still water's CFL step (nor than a row).
        let longest_step = if gravity_wave > 0.0 { (s.cfl * s.dx / gravity_wave).min(interval) } else { interval };
        let steps = s.t_end / longest_step;
        if steps > MAX_STEPS {
            // Name what is out of the ordinary: a tiny cfl, a gravity over 100 g, or else t_end.
            let key = if s.cfl < MIN_SENSIBLE_CFL {
                "simulation.cfl"
            } else if g > 100.0 * 9.81 {
                "domain.gravity"
            } else {
                "simulation.t_end"
            };
            return Err(invalid(key, format!("{} s takes at least {steps:.3e} steps (none is longer than {longest_step:.3e} s: cfl dx / sqrt(|g| dx) at cfl = {}, dx = {} m, |g| = {} m/s^2), more than the {MAX_STEPS:e} a run may take", num(s.t_end), num(s.cfl), num(s.dx), num(g))));
        }
        let rows = s.t_end / interval;
        if rows > MAX_ROWS {
            return Err(invalid(
                "output.interval",
                format!("{} s gives {rows:.3e} rows over simulation.t_end = {} s, more than the {MAX_ROWS:e} a run may write", num(interval), num(s.t_end)),
            ));
        }
        let cell_volume = s.dx.powi(d as i32);
        let liquid: f64 = self.fluid.region.iter().map(|r| self.region_volume(r)).sum();
        let particles = liquid / cell_volume * self.particles_per_cell() as f64;
        if particles > MAX_PARTICLES {
            return Err(invalid(
                "simulation.dx",
                format!(
                    "{} m seeds about {particles:.3e} particles ({} a cell), more than the {MAX_PARTICLES:e} this solver allows (about 20 GB)",
                    num(s.dx),
                    self.particles_per_cell()
                ),
            ));
        }
        Ok(())
    }

    /// A fluid region's volume within the domain, m^3 (2D: m^2); an upper bound
    /// for a polygon that leaves the domain.
    fn region_volume(&self, r: &Region) -> f64 {
        let d = self.simulation.dimension;
        let (lo, hi) = (&self.domain.min, &self.domain.max);
        if let Some(b) = &r.box_ {
            return (0..d).map(|a| (b.max[a].min(hi[a]) - b.min[a].max(lo[a])).max(0.0)).product();
        }
        if let Some(p) = &r.polygon {
            let n = p.len();
            let area = 0.5 * (0..n).map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1]).sum::<f64>().abs();
            let depth = if d == 3 { hi[1] - lo[1] } else { 1.0 };
            return area * depth;
        }
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimal() -> String {
        r#"{"simulation": {"dimension": 2, "dx": 0.1, "t_end": 1.0},
            "domain": {"min": [0, 0], "max": [1, 1]},
            "fluid": {"region": [{"box": {"min": [0, 0], "max": [0.5, 0.5]}}]}}"#
            .to_string()
    }

    #[test]
    fn defaults_are_filled_in() {
        let s = Scene::from_json(&minimal()).unwrap();
        assert_eq!(s.particles_per_cell(), 4);
        assert_eq!(s.gravity(), vec![0.0, -9.81]);
        assert_eq!(s.simulation.transfer, Transfer::Flip);
        assert_eq!(s.output.interval, 0.02);
    }

    #[test]
    fn a_resolved_scene_resolves_to_itself() {
        for json in [minimal(), full_2d(), full_3d()] {
            let raw = Raw::from_json(&serde_json::from_str(&json).unwrap());
            let (once, scene) = resolve(&raw).unwrap();
            let (twice, _) = resolve(&once).unwrap();
            assert_eq!(once, twice);
            // The typed scene checks as the file did.
            scene.validate().unwrap();
        }
    }

    #[test]
    fn defaults_are_those_of_a_minimal_scene() {
        let d = defaults(3).unwrap();
        let sim = d.get("simulation").unwrap();
        assert_eq!(sim.get("particles_per_cell"), Some(&Raw::Int(8)));
        assert_eq!(sim.get("dx"), None);
        let g = d.get("domain").unwrap().get("gravity").unwrap();
        assert_eq!(g, &Raw::Array(vec![Raw::Float(0.0), Raw::Float(0.0), Raw::Float(-9.81)]));
        assert_eq!(d.get("output").unwrap().get("interval"), Some(&Raw::Float(0.02)));
    }

    #[test]
    fn cells_are_rounded_as_the_grid_rounds_them() {
        assert_eq!(cells_per_axis(&[0.0, 0.0], &[1.0, 0.25], 0.1), vec![10, 3]);
    }

    #[test]
    fn bad_values_name_their_key() {
        let bad = minimal().replace("\"dx\": 0.1", "\"dx\": -0.1");
        let e = Scene::from_json(&bad).unwrap_err().to_string();
        assert!(e.starts_with("simulation.dx"), "{e}");
        let bad = minimal().replace("\"max\": [1, 1]", "\"max\": [1]");
        let e = Scene::from_json(&bad).unwrap_err().to_string();
        assert!(e.starts_with("domain.max"), "{e}");
        let bad = minimal().replace("\"t_end\": 1.0", "\"t_end\": 1.0, \"particles_per_cell\": 5");
        assert!(Scene::from_json(&bad).is_err());
    }

    /// A 2D scene with every new section, as the Python loader writes it (defaults filled in).
    fn full_2d() -> String {
        r#"{"simulation": {"dimension": 2, "dx": 0.05, "t_end": 1.0},
            "domain": {"min": [0, 0], "max": [10, 1]},
            "fluid": {"region": [{"box": {"min": [0.2, 0], "max": [10, 0.45]}}]},
            "solid": [{"name": "foundation", "box": {"min": [6, 0], "max": [7, 0.2]}},
                      {"name": "beach", "polygon": [[8, 0], [10, 0], [10, 0.5]]}],
            "paddle": [{"name": "paddle", "kind": "flap", "x": 0.1, "hinge_z": 0.0,
                        "wave": {"height": 0.15, "period": 1.3}, "ramp": 2.6}],
            "absorber": [{"x_min": 9.0, "x_max": 10.0}],
            "body": [{"name": "caisson", "box": {"size": [0.4, 0.5]}, "center": [6.5, 0.45],
                      "density": 1440.0, "velocity": [0, 0], "angular_velocity": [0], "angle": 0.0,
                      "dofs": ["x"], "force": [0, 0], "coupling": "implicit",
                      "friction": {"against": "foundation", "static": 0.6, "dynamic": 0.5,
                                   "threshold_velocity": 0.001}},
                     {"name": "log", "circle": {"radius": 0.1}, "center": [3, 0.6], "mass": 20.0}],
            "gauge": [{"name": "g1", "x": 2.0}],
            "probe": [{"name": "p1", "position": [6.3, 0.3]}]}"#
            .to_string()
    }

    fn full_3d() -> String {
        r#"{"simulation": {"dimension": 3, "dx": 0.1, "t_end": 1.0},
            "domain": {"min": [0, 0, 0], "max": [4, 1, 1]},
            "fluid": {"region": [{"box": {"min": [0.2, 0, 0], "max": [4, 1, 0.5]}}]},
            "solid": [{"name": "reef", "mesh": "/data/reef.stl"}],
            "paddle": [{"name": "pad", "kind": "piston", "x": 0.1, "stroke": "/data/stroke.csv"}],
            "body": [{"name": "ball", "sphere": {"radius": 0.1}, "center": [2, 0.5, 0.6], "density": 500.0,
                      "orientation": [0.7071067811865476, 0, 0, 0.7071067811865476],
                      "angular_velocity": [0, 0, 1], "dofs": ["x", "z", "ry"]},
                     {"name": "crate", "box": {"size": [0.2, 0.2, 0.2]}, "center": [3, 0.5, 0.6], "mass": 4.0}]}"#
            .to_string()
    }

    fn error_of(json: &str) -> String {
        Scene::from_json(json).unwrap_err().to_string()
    }

    #[test]
    fn new_sections_parse_with_their_defaults() {
        let s = Scene::from_json(&full_2d()).unwrap();
        assert_eq!(s.solid.len(), 2);
        assert_eq!(s.paddle[0].kind, PaddleKind::Flap);
        assert_eq!(s.absorber[0].strength, None);
        assert_eq!(s.body[1].coupling, Coupling::Implicit);
        assert_eq!(s.body[0].friction.as_ref().unwrap().static_, 0.6);
        let s = Scene::from_json(&full_3d()).unwrap();
        assert_eq!(s.paddle[0].ramp, 0.0);
        assert_eq!(s.body[0].angle, 0.0);
    }

    #[test]
    fn bad_new_sections_name_their_key() {
        let cases: &[(&str, &str, &str)] = &[
            ("\"density\": 1440.0", "\"density\": -1.0", "body.caisson.density"),
            ("\"density\": 1440.0", "\"density\": 1440.0, \"mass\": 3.0", "body.caisson: needs exactly one of density or mass, got both"),
            ("\"threshold_velocity\": 0.001", "\"threshold_velocity\": 0.0", "body.caisson.friction.threshold_velocity"),
            ("\"dynamic\": 0.5", "\"dynamic\": 0.7", "body.caisson.friction.dynamic: must be <="),
            ("\"against\": \"foundation\"", "\"against\": \"rock\"", "body.caisson.friction.against: no [[solid]] named \"rock\""),
            ("\"dofs\": [\"x\"]", "\"dofs\": [\"x\", \"y\"]", "body.caisson.dofs[1]"),
            ("\"dofs\": [\"x\"]", "\"dofs\": [\"x\", \"x\"]", "body.caisson.dofs[1]: \"x\" is listed twice"),
            ("\"angular_velocity\": [0]", "\"angular_velocity\": [0, 0, 0]", "body.caisson.angular_velocity"),
            ("\"center\": [3, 0.6]", "\"center\": [6.6, 0.6]", "body.log: overlaps body 'caisson'"),
            ("\"center\": [3, 0.6]", "\"center\": [3, 0.95]", "body.log.center: the body about [3.0, 0.95] spans"),
            ("\"circle\": {\"radius\": 0.1}", "\"sphere\": {\"radius\": 0.1}", "body.log.sphere: spheres are 3D only"),
            ("\"name\": \"log\"", "\"name\": \"g1\"", "gauge[0].name: \"g1\" is already"),
            ("\"name\": \"log\"", "\"name\": \"foundation\"", "body[1].name: \"foundation\" is already"),
            ("\"height\": 0.15", "\"height\": -0.01", "paddle.paddle.wave.height: must be >= 0, got -0.01"),
            ("\"ramp\": 2.6", "\"ramp\": -1.0", "paddle.paddle.ramp"),
            ("\"ramp\": 2.6", "\"ramp\": 2.6, \"stroke\": \"/a.csv\"", "paddle.paddle: needs exactly one of wave or stroke, got both"),
            ("\"x\": 0.1,", "\"x\": 0.3,", "paddle.paddle.x: 0.3 is right of the start of fluid.region[0]"),
            ("\"hinge_z\": 0.0", "\"hinge_z\": 1.5", "paddle.paddle.hinge_z"),
            ("\"kind\": \"flap\"", "\"kind\": \"piston\"", "paddle.paddle.hinge_z: only a kind = \"flap\""),
            ("\"x_max\": 10.0", "\"x_max\": 8.0", "absorber[0].x_max: must be > x_min"),
            ("\"x_max\": 10.0", "\"x_max\": 11.0", "absorber[0].x_max: 11.0 lies outside"),
            ("\"x_max\": 10.0}", "\"x_max\": 10.0, \"strength\": 0.0}", "absorber[0].strength"),
            ("[[8, 0], [10, 0], [10, 0.5]]", "[[8, 0], [10, 0.5], [10, 0]]", "solid.beach.polygon: vertices must go counter-clockwise"),
            ("\"max\": [7, 0.2]", "\"max\": [7, 1.2]", "solid.foundation.box.max"),
            ("\"name\": \"beach\", \"polygon\"", "\"name\": \"beach\", \"mesh\": \"b.stl\", \"polygon\"", "solid.beach: needs exactly one of"),
        ];
        for (old, new, start) in cases {
            assert!(full_2d().contains(old), "{old}");
            let e = error_of(&full_2d().replacen(old, new, 1));
            assert!(e.starts_with(start), "{start} -> {e}");
        }
        let cases3: &[(&str, &str, &str)] = &[
            ("\"/data/reef.stl\"", "\"\"", "solid.reef.mesh: expected a file path"),
            ("\"/data/stroke.csv\"", "\" \"", "paddle.pad.stroke"),
            ("0.7071067811865476, 0, 0, 0.7071067811865476", "0, 0, 0, 0", "body.ball.orientation: must be a non-zero quaternion"),
            ("\"mass\": 4.0", "\"mass\": 4.0, \"angle\": 0.5", "body.crate.angle: not used in 3D"),
            ("\"dofs\": [\"x\", \"z\", \"ry\"]", "\"dofs\": [\"rot\"]", "body.ball.dofs[0]"),
            ("\"center\": [3, 0.5, 0.6]", "\"center\": [2.2, 0.5, 0.6]", "body.crate: overlaps body 'ball'"),
        ];
        for (old, new, start) in cases3 {
            assert!(full_3d().contains(old), "{old}");
            let e = error_of(&full_3d().replacen(old, new, 1));
            assert!(e.starts_with(start), "{start} -> {e}");
        }
    }

    #[test]
    fn rotated_box_bounds_use_the_rotated_extent() {
        // A 0.9 x 0.1 slab with its centre 0.3 m up fits lying flat, not turned up by 90 degrees.
        let flat = full_2d().replacen("\"size\": [0.4, 0.5]", "\"size\": [0.9, 0.1]", 1).replacen("[6.5, 0.45]", "[6.5, 0.3]", 1);
        Scene::from_json(&flat).unwrap();
        let e = error_of(&flat.replacen("\"angle\": 0.0", "\"angle\": 1.5707963", 1));
        assert!(e.starts_with("body.caisson.center"), "{e}");
    }

    #[test]
    fn two_paddles_are_refused() {
        let two = full_2d().replacen("\"paddle\": [{", "\"paddle\": [{\"name\": \"p2\", \"kind\": \"piston\", \"x\": 0.05, \"stroke\": \"/s.csv\"}, {", 1);
        assert!(error_of(&two).starts_with("paddle: at most one"));
    }
}
