//! The one check of a scene as its author wrote it: every key of the TOML
//! tree (as parsed, `--set` applied) is typed, range-checked and placed, and
//! every default filled in, with the first fault reported in one line that
//! starts with its dotted key path (`simulation.dx: must be > 0, got -0.01`).
//! File paths are checked to be paths; whether the files exist is the
//! loader's business (it resolves them relative to the scene file).

use super::{invalid, SceneError, MAX_CELLS, MAX_CELLS_PER_AXIS, MAX_CFL};

type R<T> = Result<T, SceneError>;

/// A value of the scene tree as TOML has it (tables keep their key order).
#[derive(Clone, Debug, PartialEq)]
pub enum Raw {
    /// `true` or `false`.
    Bool(bool),
    /// An integer (wider than TOML's, so that `seed = 2^64` is refused by value).
    Int(i128),
    /// A float, possibly not finite.
    Float(f64),
    /// A string.
    Str(String),
    /// An array.
    Array(Vec<Raw>),
    /// A table, keys in the order written.
    Table(Vec<(String, Raw)>),
    /// Anything else (a TOML date, say): its type's name and how it reads.
    Other {
        /// Type name, for "got ... (type)".
        kind: String,
        /// The value as text.
        text: String,
    },
}

impl Raw {
    /// From JSON; `null` is an absent key (a typed scene's unset option).
    pub fn from_json(v: &serde_json::Value) -> Raw {
        use serde_json::Value as V;
        match v {
            V::Null => Raw::Other { kind: "null".into(), text: "null".into() },
            V::Bool(b) => Raw::Bool(*b),
            V::Number(n) => match (n.as_i64(), n.as_u64()) {
                (Some(i), _) => Raw::Int(i.into()),
                (None, Some(u)) => Raw::Int(u.into()),
                _ => Raw::Float(n.as_f64().unwrap_or(f64::NAN)),
            },
            V::String(s) => Raw::Str(s.clone()),
            V::Array(a) => Raw::Array(a.iter().map(Raw::from_json).collect()),
            V::Object(o) => Raw::Table(o.iter().filter(|(_, x)| !x.is_null()).map(|(k, x)| (k.clone(), Raw::from_json(x))).collect()),
        }
    }

    /// As JSON (the resolved scene holds finite numbers only).
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value as V;
        match self {
            Raw::Bool(b) => V::Bool(*b),
            Raw::Int(i) => i64::try_from(*i).map(V::from).or_else(|_| u64::try_from(*i).map(V::from)).unwrap_or(V::Null),
            Raw::Float(x) => serde_json::Number::from_f64(*x).map_or(V::Null, V::Number),
            Raw::Str(s) => V::String(s.clone()),
            Raw::Array(a) => V::Array(a.iter().map(Raw::to_json).collect()),
            Raw::Table(t) => V::Object(t.iter().map(|(k, v)| (k.clone(), v.to_json())).collect()),
            Raw::Other { .. } => V::Null,
        }
    }

    /// The value's entry `name`, if it is a table that has one.
    pub fn get(&self, name: &str) -> Option<&Raw> {
        match self {
            Raw::Table(t) => t.iter().find(|(k, _)| k == name).map(|(_, v)| v),
            _ => None,
        }
    }

    fn kind(&self) -> &str {
        match self {
            Raw::Bool(_) => "boolean",
            Raw::Int(_) => "integer",
            Raw::Float(_) => "float",
            Raw::Str(_) => "string",
            Raw::Array(_) => "array",
            Raw::Table(_) => "table",
            Raw::Other { kind, .. } => kind,
        }
    }

    /// The value as its author wrote it in TOML.
    fn text(&self) -> String {
        match self {
            Raw::Bool(b) => b.to_string(),
            Raw::Int(i) => i.to_string(),
            Raw::Float(x) => float_text(*x),
            Raw::Str(s) => serde_json::to_string(s).unwrap_or_default(),
            Raw::Array(a) => format!("[{}]", a.iter().map(Raw::text).collect::<Vec<_>>().join(", ")),
            Raw::Table(t) => format!("{{{}}}", t.iter().map(|(k, v)| format!("{k} = {}", v.text())).collect::<Vec<_>>().join(", ")),
            Raw::Other { text, .. } => text.clone(),
        }
    }

    fn got(&self) -> String {
        format!("got {} ({})", self.text(), self.kind())
    }
}

/// A float as Python's `repr` writes it (`0.0`, `1e-08`, `inf`): the form the
/// messages have always shown.
pub fn float_text(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    // Shortest round-trip digits and the decimal exponent.
    let sci = format!("{:e}", x.abs());
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let digits: String = mantissa.chars().filter(|c| c.is_ascii_digit()).collect();
    let sign = if x.is_sign_negative() { "-" } else { "" };
    if (-4..16).contains(&exp) {
        let n = digits.len() as i32;
        let body = if exp < 0 {
            format!("0.{}{}", "0".repeat((-exp - 1) as usize), digits)
        } else if exp + 1 >= n {
            format!("{}{}.0", digits, "0".repeat((exp + 1 - n) as usize))
        } else {
            format!("{}.{}", &digits[..(exp + 1) as usize], &digits[(exp + 1) as usize..])
        };
        return format!("{sign}{body}");
    }
    let m = if digits.len() > 1 { format!("{}.{}", &digits[..1], &digits[1..]) } else { digits };
    format!("{sign}{m}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
}

/// `x` to `precision` significant digits as C's `%g` writes it (`6.4e+07`, `0.25`).
pub fn general(x: f64, precision: usize) -> String {
    if !x.is_finite() {
        return float_text(x);
    }
    let p = precision.max(1);
    let sci = format!("{:.*e}", p - 1, x);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let trim = |s: String| if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if exp < -4 || exp >= p as i32 {
        return format!("{}e{}{:02}", trim(mantissa.to_string()), if exp < 0 { '-' } else { '+' }, exp.abs());
    }
    trim(format!("{:.*}", (p as i32 - 1 - exp).max(0) as usize, x))
}

fn fail<T>(key: &str, problem: impl Into<String>) -> R<T> {
    Err(invalid(key, problem))
}

fn join(key: &str, name: &str) -> String {
    if key.is_empty() {
        name.to_string()
    } else {
        format!("{key}.{name}")
    }
}

fn quoted(items: &[&str]) -> String {
    items.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", ")
}

fn table<'a>(key: &str, v: &'a Raw) -> R<&'a [(String, Raw)]> {
    match v {
        Raw::Table(t) => Ok(t),
        _ => fail(key, format!("expected a table, {}", v.got())),
    }
}

fn lookup<'a>(t: &'a [(String, Raw)], name: &str) -> Option<&'a Raw> {
    t.iter().find(|(k, _)| k == name).map(|(_, v)| v)
}

/// Difflib's ratio of two strings (Ratcliff & Obershelp): 2 M / T.
fn similarity(a: &str, b: &str) -> f64 {
    fn matches(a: &[char], b: &[char]) -> usize {
        let (mut best, mut ia, mut ib) = (0, 0, 0);
        for i in 0..a.len() {
            for j in 0..b.len() {
                let mut n = 0;
                while i + n < a.len() && j + n < b.len() && a[i + n] == b[j + n] {
                    n += 1;
                }
                if n > best {
                    (best, ia, ib) = (n, i, j);
                }
            }
        }
        if best == 0 {
            return 0;
        }
        best + matches(&a[..ia], &b[..ib]) + matches(&a[ia + best..], &b[ib + best..])
    }
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    if a.is_empty() && b.is_empty() {
        return 1.0;
    }
    2.0 * matches(&a, &b) as f64 / (a.len() + b.len()) as f64
}

/// Every key of `t` must be one of `allowed`; an unknown one names the nearest known one.
fn known(key: &str, t: &[(String, Raw)], allowed: &[&str]) -> R<()> {
    for (k, _) in t {
        if !allowed.contains(&k.as_str()) {
            let near = allowed.iter().map(|a| (similarity(k, a), *a)).filter(|(r, _)| *r >= 0.6).fold(None, |best: Option<(f64, &str)>, c| match best {
                Some(b) if b.0 >= c.0 => Some(b),
                _ => Some(c),
            });
            let hint = match near {
                Some((_, n)) => format!("did you mean '{n}'?"),
                None => format!("expected one of {}", allowed.join(", ")),
            };
            return fail(&join(key, k), format!("unknown key ({hint})"));
        }
    }
    Ok(())
}

fn required<'a>(key: &str, t: &'a [(String, Raw)], name: &str) -> R<&'a Raw> {
    lookup(t, name).ok_or_else(|| invalid(join(key, name), "missing required key"))
}

/// The range a number must lie in.
#[derive(Clone, Copy, Default)]
struct Range {
    gt: Option<f64>,
    ge: Option<f64>,
    le: Option<f64>,
}

const ANY: Range = Range { gt: None, ge: None, le: None };
const POSITIVE: Range = Range { gt: Some(0.0), ge: None, le: None };
const NON_NEGATIVE: Range = Range { gt: None, ge: Some(0.0), le: None };

/// A finite number (integers accepted) within `range`.
fn number(key: &str, v: &Raw, range: Range) -> R<f64> {
    let x = match v {
        Raw::Int(i) => *i as f64,
        Raw::Float(x) => *x,
        _ => return fail(key, format!("expected a number, {}", v.got())),
    };
    if !x.is_finite() {
        return fail(key, format!("must be finite, got {}", v.text()));
    }
    let low_ok = range.gt.is_none_or(|g| x > g) && range.ge.is_none_or(|g| x >= g);
    if !low_ok || range.le.is_some_and(|l| x > l) {
        let low = range.gt.map(|g| format!("({g}")).or(range.ge.map(|g| format!("[{g}")));
        if let (Some(low), Some(le)) = (&low, range.le) {
            return fail(key, format!("must lie in {low}, {le}], got {}", v.text()));
        }
        let cond = match (range.gt, range.ge, range.le) {
            (Some(g), _, _) => format!("> {g}"),
            (_, Some(g), _) => format!(">= {g}"),
            (_, _, Some(l)) => format!("<= {l}"),
            _ => unreachable!("a number out of no range"),
        };
        return fail(key, format!("must be {cond}, got {}", v.text()));
    }
    Ok(x)
}

fn number_or(key: &str, v: Option<&Raw>, default: f64, range: Range) -> R<f64> {
    v.map_or(Ok(default), |v| number(key, v, range))
}

fn integer(key: &str, v: &Raw, ge: Option<i128>) -> R<i128> {
    let Raw::Int(i) = v else {
        return fail(key, format!("expected an integer, {}", v.got()));
    };
    if let Some(g) = ge.filter(|g| i < g) {
        return fail(key, format!("must be >= {g}, got {i}"));
    }
    Ok(*i)
}

fn choice(key: &str, v: &Raw, choices: &[&str]) -> R<String> {
    match v {
        Raw::Str(s) if choices.contains(&s.as_str()) => Ok(s.clone()),
        _ => fail(key, format!("must be one of {}, {}", quoted(choices), v.got())),
    }
}

fn choice_or(key: &str, v: Option<&Raw>, default: &str, choices: &[&str]) -> R<String> {
    v.map_or(Ok(default.to_string()), |v| choice(key, v, choices))
}

fn flag(key: &str, v: &Raw) -> R<bool> {
    match v {
        Raw::Bool(b) => Ok(*b),
        _ => fail(key, format!("expected true or false, {}", v.got())),
    }
}

/// `n` finite numbers; `what` says what they are (`(dimension 2)`, `[w, x, y, z]`).
fn vector(key: &str, v: &Raw, n: usize, what: &str) -> R<Vec<f64>> {
    let Raw::Array(a) = v else {
        return fail(key, format!("expected {n} numbers {what}, {}", v.got()));
    };
    if a.len() != n {
        return fail(key, format!("expected {n} numbers {what}, got {}", a.len()));
    }
    a.iter().enumerate().map(|(i, x)| number(&format!("{key}[{i}]"), x, ANY)).collect()
}

fn numbers(v: &[f64]) -> Raw {
    Raw::Array(v.iter().map(|&x| Raw::Float(x)).collect())
}

fn numbers_text(v: &[f64]) -> String {
    numbers(v).text()
}

/// A name: a CSV column prefix and a `--set` address, unique across the scene's named entries.
fn name(key: &str, v: &Raw, used: &[(String, String)]) -> R<String> {
    let ok = |s: &str| {
        let mut c = s.chars();
        c.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_') && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    match v {
        Raw::Str(s) if ok(s) => match used.iter().find(|(n, _)| n == s) {
            Some((_, entry)) => fail(key, format!("{} is already the name of {entry}", v.text())),
            None => Ok(s.clone()),
        },
        _ => fail(key, format!("must be an identifier (letters, digits, _; not starting with a digit), {}", v.got())),
    }
}

/// The one key of `options` that `t` has; an error if it has none or several.
fn one_of<'a>(key: &str, t: &[(String, Raw)], options: &[&'a str]) -> R<&'a str> {
    let present: Vec<&str> = options.iter().copied().filter(|o| lookup(t, o).is_some()).collect();
    if present.len() == 1 {
        return Ok(present[0]);
    }
    let want = format!("{} or {}", options[..options.len() - 1].join(", "), options[options.len() - 1]);
    let got = match (present.len(), options.len()) {
        (0, 2) => "neither".to_string(),
        (0, _) => "none".to_string(),
        (_, 2) => "both".to_string(),
        _ => present.join(" and "),
    };
    fail(key, format!("needs exactly one of {want}, got {got}"))
}

/// A file path as written (the loader makes it absolute and checks the file is there).
fn file(key: &str, v: &Raw) -> R<String> {
    match v {
        Raw::Str(s) if !s.trim().is_empty() => Ok(s.clone()),
        _ => fail(key, format!("expected a file path, {}", v.got())),
    }
}

/// An array of tables (`[[section]]`).
fn entries<'a>(key: &str, v: Option<&'a Raw>) -> R<&'a [Raw]> {
    match v {
        None => Ok(&[]),
        Some(Raw::Array(a)) => Ok(a),
        Some(Raw::Table(_)) => fail(key, format!("expected an array of tables, [[{key}]], got a single table")),
        Some(v) => fail(key, format!("expected an array of tables, {}", v.got())),
    }
}

/// The tank's box, for the "inside the domain" checks (with a relative tolerance of 1e-9).
struct Domain {
    lo: Vec<f64>,
    hi: Vec<f64>,
    eps: f64,
}

impl Domain {
    fn check_axes(&self, key: &str, p: &[f64], axes: &[usize]) -> R<()> {
        if p.iter().zip(axes).any(|(&x, &a)| !(self.lo[a] - self.eps <= x && x <= self.hi[a] + self.eps)) {
            let at = if p.len() > 1 { numbers_text(p) } else { float_text(p[0]) };
            return fail(key, format!("{at} lies outside the domain (min {}, max {})", numbers_text(&self.lo), numbers_text(&self.hi)));
        }
        Ok(())
    }

    fn check(&self, key: &str, p: &[f64]) -> R<()> {
        self.check_axes(key, p, &(0..p.len()).collect::<Vec<_>>())
    }
}

/// Signed (shoelace) area, > 0 counter-clockwise.
pub(super) fn polygon_area(p: &[Vec<f64>]) -> f64 {
    0.5 * (0..p.len())
        .map(|i| {
            let (a, b) = (&p[i], &p[(i + 1) % p.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Area centroid of a polygon of non-zero area.
fn polygon_centroid(p: &[Vec<f64>]) -> [f64; 2] {
    let a6 = 6.0 * polygon_area(p);
    let (mut cx, mut cz) = (0.0, 0.0);
    for i in 0..p.len() {
        let (a, b) = (&p[i], &p[(i + 1) % p.len()]);
        let w = a[0] * b[1] - b[0] * a[1];
        cx += (a[0] + b[0]) * w;
        cz += (a[1] + b[1]) * w;
    }
    [cx / a6, cz / a6]
}

/// A 2D polygon: at least 3 `[x, z]` vertices, counter-clockwise, inside `dom` if given.
fn polygon(key: &str, v: &Raw, d: usize, dom: Option<&Domain>) -> R<Vec<Vec<f64>>> {
    if d != 2 {
        return fail(key, "polygons are 2D only (dimension 3)");
    }
    let Raw::Array(a) = v else {
        return fail(key, format!("expected an array of [x, z] vertices, {}", v.got()));
    };
    if a.len() < 3 {
        return fail(key, format!("needs at least 3 vertices, got {}", a.len()));
    }
    let pts = a.iter().enumerate().map(|(i, p)| vector(&format!("{key}[{i}]"), p, 2, "[x, z]")).collect::<R<Vec<_>>>()?;
    if let Some(dom) = dom {
        for (i, p) in pts.iter().enumerate() {
            dom.check(&format!("{key}[{i}]"), p)?;
        }
    }
    let area = polygon_area(&pts);
    if area <= 0.0 {
        return fail(key, format!("vertices must go counter-clockwise around a non-zero area, got signed area {}", general(area, 6)));
    }
    Ok(pts)
}

fn polygon_raw(pts: &[Vec<f64>]) -> Raw {
    Raw::Array(pts.iter().map(|p| numbers(p)).collect())
}

/// A world box `{min, max}`, max > min, inside the domain; and its lower corner.
fn world_box(key: &str, v: &Raw, d: usize, dom: &Domain) -> R<(Raw, Vec<f64>)> {
    let b = table(key, v)?;
    known(key, b, CORNER_BOX_KEYS)?;
    let what = format!("(dimension {d})");
    let lo = vector(&format!("{key}.min"), required(key, b, "min")?, d, &what)?;
    let hi = vector(&format!("{key}.max"), required(key, b, "max")?, d, &what)?;
    if lo.iter().zip(&hi).any(|(l, h)| h <= l) {
        return fail(&format!("{key}.max"), format!("must be > box.min on every axis, got {} (min {})", numbers_text(&hi), numbers_text(&lo)));
    }
    dom.check(&format!("{key}.min"), &lo)?;
    dom.check(&format!("{key}.max"), &hi)?;
    Ok((Raw::Table(vec![("min".into(), numbers(&lo)), ("max".into(), numbers(&hi))]), lo))
}

/// A table under construction, keys in the order the resolved scene shows them.
#[derive(Default)]
struct Out(Vec<(String, Raw)>);

impl Out {
    fn put(&mut self, k: &str, v: Raw) {
        self.0.push((k.to_string(), v));
    }
    fn done(self) -> Raw {
        Raw::Table(self.0)
    }
}

/// The scene's sections, the top of [`SCENE_TABLES`].
pub const SECTIONS: &[&str] = &["simulation", "domain", "fluid", "solid", "paddle", "absorber", "body", "gauge", "probe", "output"];
/// `[simulation]`.
pub const SIMULATION_KEYS: &[&str] = &[
    "dimension",
    "dx",
    "t_end",
    "cfl",
    "transfer",
    "flip_ratio",
    "particles_per_cell",
    "seed",
    "pressure_solver",
    "pressure_tolerance",
    "volume_correction",
    "surface_band",
    "surface_backtrace",
    "pic_share",
    "integrator",
];
/// `[domain]`.
pub const DOMAIN_KEYS: &[&str] = &["min", "max", "gravity"];
/// `[fluid]`.
pub const FLUID_KEYS: &[&str] = &["density", "viscosity", "region"];
/// `[[fluid.region]]`.
pub const REGION_KEYS: &[&str] = &["box", "polygon"];
/// `[[solid]]`.
pub const SOLID_KEYS: &[&str] = &["name", "box", "polygon", "mesh", "moment_about"];
/// `[[paddle]]`.
pub const PADDLE_KEYS: &[&str] = &["name", "kind", "x", "hinge_z", "wave", "stroke", "ramp", "absorption"];
/// A paddle's `wave`.
pub const WAVE_KEYS: &[&str] =
    &["height", "period", "spectrum", "hs", "tp", "gamma", "seed", "components", "f_min", "f_max", "solitary", "bichromatic", "order"];
/// `[[absorber]]`.
pub const ABSORBER_KEYS: &[&str] = &["x_min", "x_max", "strength"];
/// `[[body]]`.
pub const BODY_KEYS: &[&str] = &[
    "name",
    "box",
    "circle",
    "sphere",
    "polygon",
    "mesh",
    "center",
    "density",
    "mass",
    "velocity",
    "angular_velocity",
    "angle",
    "orientation",
    "dofs",
    "friction",
    "force",
    "coupling",
];
/// A body's `friction`.
pub const FRICTION_KEYS: &[&str] = &["against", "static", "dynamic", "threshold_velocity"];
/// `[[gauge]]`.
pub const GAUGE_KEYS: &[&str] = &["name", "x", "position"];
/// `[[probe]]`.
pub const PROBE_KEYS: &[&str] = &["name", "position"];
/// `[output]`.
pub const OUTPUT_KEYS: &[&str] = &["interval", "frames", "checkpoint_interval", "checkpoint_keep"];
/// A box by its corners (`fluid.region.box`, `solid.box`).
pub const CORNER_BOX_KEYS: &[&str] = &["min", "max"];
/// A body's `box`.
pub const BODY_BOX_KEYS: &[&str] = &["size"];
/// A body's `circle` or `sphere`.
pub const BALL_KEYS: &[&str] = &["radius"];

/// Whether a key holds one table or an array of tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableKind {
    /// One table (`[simulation]`, a body's `friction`).
    Table,
    /// An array of tables (`[[body]]`), its entries addressed by name or index.
    Array,
}

/// Every table of a scene, by its path without entry selectors (`""` the
/// scene itself), parents before children: one table or an array of tables,
/// and its keys. The check reads each table's keys from here; Python's
/// `--set` walks the same tree (`scene_keys`).
pub const SCENE_TABLES: &[(&str, TableKind, &[&str])] = &[
    ("", TableKind::Table, SECTIONS),
    ("simulation", TableKind::Table, SIMULATION_KEYS),
    ("domain", TableKind::Table, DOMAIN_KEYS),
    ("fluid", TableKind::Table, FLUID_KEYS),
    ("fluid.region", TableKind::Array, REGION_KEYS),
    ("fluid.region.box", TableKind::Table, CORNER_BOX_KEYS),
    ("solid", TableKind::Array, SOLID_KEYS),
    ("solid.box", TableKind::Table, CORNER_BOX_KEYS),
    ("paddle", TableKind::Array, PADDLE_KEYS),
    ("paddle.wave", TableKind::Table, WAVE_KEYS),
    ("absorber", TableKind::Array, ABSORBER_KEYS),
    ("body", TableKind::Array, BODY_KEYS),
    ("body.box", TableKind::Table, BODY_BOX_KEYS),
    ("body.circle", TableKind::Table, BALL_KEYS),
    ("body.sphere", TableKind::Table, BALL_KEYS),
    ("body.friction", TableKind::Table, FRICTION_KEYS),
    ("gauge", TableKind::Array, GAUGE_KEYS),
    ("probe", TableKind::Array, PROBE_KEYS),
    ("output", TableKind::Table, OUTPUT_KEYS),
];
const BODY_SHAPES: &[&str] = &["box", "circle", "sphere", "polygon", "mesh"];

fn dofs_of(d: usize) -> &'static [&'static str] {
    if d == 2 {
        &["x", "z", "rot"]
    } else {
        &["x", "y", "z", "rx", "ry", "rz"]
    }
}

/// Check every key of a scene as written and return it with every default filled in.
pub fn resolve(raw: &Raw) -> R<Raw> {
    let top = table("", raw).map_err(|_| invalid("scene", format!("expected a table, {}", raw.got())))?;
    known("", top, SECTIONS)?;
    let sim_raw = lookup(top, "simulation").ok_or_else(|| invalid("simulation.dimension", "missing required key"))?;
    let (sim, d, dx) = simulation(sim_raw)?;
    let domain_raw = lookup(top, "domain").ok_or_else(|| invalid("domain.min", "missing required key"))?;
    let (domain, dom) = domain(domain_raw, d, dx)?;
    // One namespace for every named entry: names are column prefixes and --set addresses.
    let mut used: Vec<(String, String)> = Vec::new();
    let (fluid, x_starts) = fluid(lookup(top, "fluid"), d, &dom)?;
    let (solids, solid_names) = solids(lookup(top, "solid"), d, &dom, &mut used)?;
    let paddles = paddles(lookup(top, "paddle"), d, &dom, &x_starts, &mut used)?;
    let absorbers = absorbers(lookup(top, "absorber"), &dom)?;
    let bodies = bodies(lookup(top, "body"), d, &dom, &solid_names, &mut used)?;
    let gauges = gauges(lookup(top, "gauge"), d, &dom, &mut used)?;
    let probes = probes(lookup(top, "probe"), d, &dom, &mut used)?;
    let output = output(lookup(top, "output"))?;
    Ok(Raw::Table(vec![
        ("simulation".into(), sim),
        ("domain".into(), domain),
        ("fluid".into(), fluid),
        ("solid".into(), Raw::Array(solids)),
        ("paddle".into(), Raw::Array(paddles)),
        ("absorber".into(), Raw::Array(absorbers)),
        ("body".into(), Raw::Array(bodies)),
        ("gauge".into(), Raw::Array(gauges)),
        ("probe".into(), Raw::Array(probes)),
        ("output".into(), output),
    ]))
}

fn simulation(v: &Raw) -> R<(Raw, usize, f64)> {
    let t = table("simulation", v)?;
    known("simulation", t, SIMULATION_KEYS)?;
    let k = |n: &str| format!("simulation.{n}");
    let get = |n: &str| lookup(t, n);
    let d = integer(&k("dimension"), required("simulation", t, "dimension")?, None)?;
    if d != 2 && d != 3 {
        return fail(&k("dimension"), format!("must be 2 or 3, got {d}"));
    }
    let d = d as usize;
    let mut s = Out::default();
    s.put("dimension", Raw::Int(d as i128));
    let dx = number(&k("dx"), required("simulation", t, "dx")?, POSITIVE)?;
    s.put("dx", Raw::Float(dx));
    s.put("t_end", Raw::Float(number(&k("t_end"), required("simulation", t, "t_end")?, POSITIVE)?));
    let cfl = number_or(&k("cfl"), get("cfl"), super::default_cfl(), POSITIVE)?;
    if cfl > MAX_CFL {
        // Measured (cases/stiff/cfl_1.toml): a dam break's lowest mean particle height over
        // 4 s, against the rest state's, is 1.09 at cfl 0.5, 1.04 at 1 and 2, 0.73 at 5.
        return fail(&k("cfl"), format!("must lie in (0, {MAX_CFL}], got {}: steps that carry particles over more than one cell are not validated (a dam break at cfl 5 loses 28% of its volume in 4 s); set simulation.cfl <= {MAX_CFL} (default {})", get("cfl").map_or(String::new(), Raw::text), super::default_cfl()));
    }
    s.put("cfl", Raw::Float(cfl));
    s.put("transfer", Raw::Str(choice_or(&k("transfer"), get("transfer"), "flip", &["flip", "pic", "apic"])?));
    s.put(
        "flip_ratio",
        Raw::Float(number_or(&k("flip_ratio"), get("flip_ratio"), super::default_flip_ratio(), Range { gt: None, ge: Some(0.0), le: Some(1.0) })?),
    );
    let ppc = get("particles_per_cell").map_or(Ok(1i128 << d), |v| integer(&k("particles_per_cell"), v, None))?;
    let allowed: Vec<i128> = (1..=6i128).map(|j| j.pow(d as u32)).collect();
    if !allowed.contains(&ppc) {
        let list = allowed.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
        return fail(&k("particles_per_cell"), format!("must be k^{d} with k in 1..6 ({list}), got {ppc}"));
    }
    s.put("particles_per_cell", Raw::Int(ppc));
    let seed = get("seed").map_or(Ok(0), |v| integer(&k("seed"), v, Some(0)))?;
    if seed >= 1i128 << 64 {
        return fail(&k("seed"), format!("must be below 2^64, got {seed}"));
    }
    s.put("seed", Raw::Int(seed));
    s.put("pressure_solver", Raw::Str(choice_or(&k("pressure_solver"), get("pressure_solver"), "auto", &["auto", "cholesky", "pcg", "multigrid"])?));
    let tol = number_or(&k("pressure_tolerance"), get("pressure_tolerance"), super::default_tolerance(), POSITIVE)?;
    if tol >= 1.0 {
        return fail(&k("pressure_tolerance"), format!("must be < 1 (a relative residual), got {}", float_text(tol)));
    }
    s.put("pressure_tolerance", Raw::Float(tol));
    s.put("volume_correction", Raw::Bool(get("volume_correction").map_or(Ok(super::default_volume_correction()), |v| flag(&k("volume_correction"), v))?));
    let band = number_or(&k("surface_band"), get("surface_band"), super::DEFAULT_SURFACE_BAND, NON_NEGATIVE)?;
    if band >= 0.5 {
        return fail(&k("surface_band"), format!("must lie in [0, 0.5) (a volume fraction; 0 = the particles' surface alone), got {}", float_text(band)));
    }
    s.put("surface_band", Raw::Float(band));
    s.put("surface_backtrace", Raw::Str(choice_or(&k("surface_backtrace"), get("surface_backtrace"), "cubic", &["linear", "cubic"])?));
    s.put("pic_share", Raw::Str(choice_or(&k("pic_share"), get("pic_share"), "per_cfl_step", &["per_step", "per_cfl_step"])?));
    s.put("integrator", Raw::Str(choice_or(&k("integrator"), get("integrator"), "leapfrog", &["symplectic_euler", "leapfrog"])?));
    Ok((s.done(), d, dx))
}

fn domain(v: &Raw, d: usize, dx: f64) -> R<(Raw, Domain)> {
    let t = table("domain", v)?;
    known("domain", t, DOMAIN_KEYS)?;
    let what = format!("(dimension {d})");
    let lo = vector("domain.min", required("domain", t, "min")?, d, &what)?;
    let hi = vector("domain.max", required("domain", t, "max")?, d, &what)?;
    if lo.iter().zip(&hi).any(|(l, h)| h <= l) {
        return fail("domain.max", format!("must be > domain.min on every axis, got {} (min {})", numbers_text(&hi), numbers_text(&lo)));
    }
    let mut default_g = vec![0.0; d];
    default_g[d - 1] = -9.81;
    let g = lookup(t, "gravity").map_or(Ok(default_g), |v| vector("domain.gravity", v, d, &what))?;
    let n = super::cells_per_axis(&lo, &hi, dx);
    let (small, large) = (n.iter().copied().min().unwrap_or(0), n.iter().copied().max().unwrap_or(0));
    let axis = |m: usize| n.iter().position(|&x| x == m).unwrap_or(0);
    if small < 2 {
        return fail("simulation.dx", format!("{} leaves fewer than 2 cells along axis {}", float_text(dx), axis(small)));
    }
    if large > MAX_CELLS_PER_AXIS {
        return fail("simulation.dx", format!("{} gives {large} cells along axis {}, more than {MAX_CELLS_PER_AXIS}", float_text(dx), axis(large)));
    }
    let cells = n.iter().map(|&x| x as f64).product::<f64>();
    if cells > MAX_CELLS {
        return fail("simulation.dx", format!("{} gives {} cells, more than {}", float_text(dx), general(cells, 3), general(MAX_CELLS, 1)));
    }
    let eps = 1e-9 * lo.iter().zip(&hi).map(|(l, h)| h - l).fold(f64::NEG_INFINITY, f64::max);
    let out = Raw::Table(vec![("min".into(), numbers(&lo)), ("max".into(), numbers(&hi)), ("gravity".into(), numbers(&g))]);
    Ok((out, Domain { lo, hi, eps }))
}

/// `[fluid]`, and the x at which each region starts (a paddle must stand left of them).
fn fluid(v: Option<&Raw>, d: usize, dom: &Domain) -> R<(Raw, Vec<f64>)> {
    let empty = Raw::Table(Vec::new());
    let t = table("fluid", v.unwrap_or(&empty))?;
    known("fluid", t, FLUID_KEYS)?;
    let density = number_or("fluid.density", lookup(t, "density"), super::default_density(), POSITIVE)?;
    let viscosity = number_or("fluid.viscosity", lookup(t, "viscosity"), 0.0, NON_NEGATIVE)?;
    // No region is a dry scene: bodies, solids and paddles only (no particle, no
    // pressure solve). A region that seeds no particle is refused by the core.
    let (mut regions, mut starts) = (Vec::new(), Vec::new());
    for (i, r) in entries("fluid.region", lookup(t, "region"))?.iter().enumerate() {
        let key = format!("fluid.region[{i}]");
        let rt = table(&key, r)?;
        known(&key, rt, REGION_KEYS)?;
        if one_of(&key, rt, &["box", "polygon"])? == "box" {
            let (b, lo) = world_box(&format!("{key}.box"), lookup(rt, "box").expect("one_of found it"), d, dom)?;
            starts.push(lo[0]);
            regions.push(Raw::Table(vec![("box".into(), b)]));
        } else {
            let p = polygon(&format!("{key}.polygon"), lookup(rt, "polygon").unwrap(), d, Some(dom))?;
            starts.push(p.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min));
            regions.push(Raw::Table(vec![("polygon".into(), polygon_raw(&p))]));
        }
    }
    let out = Raw::Table(vec![("density".into(), Raw::Float(density)), ("viscosity".into(), Raw::Float(viscosity)), ("region".into(), Raw::Array(regions))]);
    Ok((out, starts))
}

fn gauges(v: Option<&Raw>, d: usize, dom: &Domain, used: &mut Vec<(String, String)>) -> R<Vec<Raw>> {
    let mut out = Vec::new();
    for (i, e) in entries("gauge", v)?.iter().enumerate() {
        let entry = format!("gauge[{i}]");
        let g = table(&entry, e)?;
        known(&entry, g, GAUGE_KEYS)?;
        let n = name(&format!("{entry}.name"), required(&entry, g, "name")?, used)?;
        used.push((n.clone(), entry));
        let k = format!("gauge.{n}");
        let mut o = Out::default();
        o.put("name", Raw::Str(n));
        if d == 2 {
            if lookup(g, "position").is_some() {
                return fail(&format!("{k}.position"), "not used in 2D: a 2D gauge takes x");
            }
            let x = number(&format!("{k}.x"), required(&k, g, "x")?, ANY)?;
            dom.check(&format!("{k}.x"), &[x])?;
            o.put("x", Raw::Float(x));
        } else {
            if lookup(g, "x").is_some() {
                return fail(&format!("{k}.x"), "not used in 3D: a 3D gauge takes position = [x, y]");
            }
            let p = vector(&format!("{k}.position"), required(&k, g, "position")?, 2, "[x, y] (dimension 3)")?;
            dom.check_axes(&format!("{k}.position"), &p, &[0, 1])?;
            o.put("position", numbers(&p));
        }
        out.push(o.done());
    }
    Ok(out)
}

fn probes(v: Option<&Raw>, d: usize, dom: &Domain, used: &mut Vec<(String, String)>) -> R<Vec<Raw>> {
    let mut out = Vec::new();
    for (i, e) in entries("probe", v)?.iter().enumerate() {
        let entry = format!("probe[{i}]");
        let p = table(&entry, e)?;
        known(&entry, p, PROBE_KEYS)?;
        let n = name(&format!("{entry}.name"), required(&entry, p, "name")?, used)?;
        used.push((n.clone(), entry));
        let k = format!("probe.{n}.position");
        let pos = vector(&k, required(&format!("probe.{n}"), p, "position")?, d, &format!("(dimension {d})"))?;
        dom.check(&k, &pos)?;
        out.push(Raw::Table(vec![("name".into(), Raw::Str(n)), ("position".into(), numbers(&pos))]));
    }
    Ok(out)
}

fn solids(v: Option<&Raw>, d: usize, dom: &Domain, used: &mut Vec<(String, String)>) -> R<(Vec<Raw>, Vec<String>)> {
    let (mut out, mut names) = (Vec::new(), Vec::new());
    for (i, e) in entries("solid", v)?.iter().enumerate() {
        let entry = format!("solid[{i}]");
        let t = table(&entry, e)?;
        known(&entry, t, SOLID_KEYS)?;
        let n = name(&format!("{entry}.name"), required(&entry, t, "name")?, used)?;
        used.push((n.clone(), entry));
        let k = format!("solid.{n}");
        let mut o = Out::default();
        o.put("name", Raw::Str(n.clone()));
        let shape = one_of(&k, t, &["box", "polygon", "mesh"])?;
        let value = lookup(t, shape).expect("one_of found it");
        match shape {
            "box" => o.put("box", world_box(&format!("{k}.box"), value, d, dom)?.0),
            "polygon" => o.put("polygon", polygon_raw(&polygon(&format!("{k}.polygon"), value, d, Some(dom))?)),
            _ => {
                if d != 3 {
                    return fail(&format!("{k}.mesh"), "meshes are 3D only (dimension 2): use polygon");
                }
                o.put("mesh", Raw::Str(file(&format!("{k}.mesh"), value)?));
            }
        }
        if let Some(m) = lookup(t, "moment_about") {
            // Any point, in the tank or not (a heel on the floor, a hinge outside).
            o.put("moment_about", numbers(&vector(&format!("{k}.moment_about"), m, d, &format!("(dimension {d})"))?));
        }
        names.push(n);
        out.push(o.done());
    }
    Ok((out, names))
}

fn paddles(v: Option<&Raw>, d: usize, dom: &Domain, x_starts: &[f64], used: &mut Vec<(String, String)>) -> R<Vec<Raw>> {
    let list = entries("paddle", v)?;
    if list.len() > 1 {
        return fail("paddle", format!("at most one [[paddle]] is supported, got {}", list.len()));
    }
    let mut out = Vec::new();
    for (i, e) in list.iter().enumerate() {
        let entry = format!("paddle[{i}]");
        let t = table(&entry, e)?;
        known(&entry, t, PADDLE_KEYS)?;
        let n = name(&format!("{entry}.name"), required(&entry, t, "name")?, used)?;
        used.push((n.clone(), entry));
        let k = format!("paddle.{n}");
        let kind = choice(&format!("{k}.kind"), required(&k, t, "kind")?, &["piston", "flap"])?;
        let x = number(&format!("{k}.x"), required(&k, t, "x")?, ANY)?;
        dom.check(&format!("{k}.x"), &[x])?;
        for (j, &x0) in x_starts.iter().enumerate() {
            if x > x0 + dom.eps {
                return fail(
                    &format!("{k}.x"),
                    format!("{} is right of the start of fluid.region[{j}] (x = {}): the water must be on the paddle's +x side", float_text(x), float_text(x0)),
                );
            }
        }
        let mut o = Out::default();
        o.put("name", Raw::Str(n));
        o.put("kind", Raw::Str(kind.clone()));
        o.put("x", Raw::Float(x));
        if kind == "flap" {
            let hinge = number_or(&format!("{k}.hinge_z"), lookup(t, "hinge_z"), dom.lo[d - 1], ANY)?;
            dom.check_axes(&format!("{k}.hinge_z"), &[hinge], &[d - 1])?;
            o.put("hinge_z", Raw::Float(hinge));
        } else if lookup(t, "hinge_z").is_some() {
            return fail(&format!("{k}.hinge_z"), "only a kind = \"flap\" paddle has a hinge");
        }
        if one_of(&k, t, &["wave", "stroke"])? == "wave" {
            o.put("wave", wave(&format!("{k}.wave"), lookup(t, "wave").unwrap())?);
        } else {
            o.put("stroke", Raw::Str(file(&format!("{k}.stroke"), lookup(t, "stroke").unwrap())?));
        }
        o.put("ramp", Raw::Float(number_or(&format!("{k}.ramp"), lookup(t, "ramp"), 0.0, NON_NEGATIVE)?));
        if let Some(a) = lookup(t, "absorption") {
            o.put("absorption", Raw::Bool(flag(&format!("{k}.absorption"), a)?));
        }
        out.push(o.done());
    }
    Ok(out)
}

/// A paddle's `wave` table, typed; which keys go together is `WaveSpec::resolve`'s check.
fn wave(key: &str, v: &Raw) -> R<Raw> {
    let w = table(key, v)?;
    known(key, w, WAVE_KEYS)?;
    let sub = |n: &str| format!("{key}.{n}");
    let solitary = lookup(w, "solitary").map_or(Ok(false), |v| flag(&sub("solitary"), v))?;
    let mut o = Out::default();
    if lookup(w, "spectrum").is_none() && !solitary {
        if let Some(comps) = lookup(w, "bichromatic") {
            if let Some((n, _)) = w.iter().find(|(n, _)| !["bichromatic", "order", "solitary"].contains(&n.as_str())) {
                return fail(&sub(n), "is not a key of a bichromatic wave (each of its two components has a height and a period)");
            }
            let list = match comps {
                Raw::Array(a) if a.len() == 2 => a,
                _ => return fail(&sub("bichromatic"), format!("expected two components {{ height, period }}, {}", comps.got())),
            };
            let mut out = Vec::new();
            for (i, c) in list.iter().enumerate() {
                let ck = format!("{key}.bichromatic[{i}]");
                let c = table(&ck, c)?;
                known(&ck, c, &["height", "period"])?;
                let h = number(&format!("{ck}.height"), required(&ck, c, "height")?, NON_NEGATIVE)?;
                let p = number(&format!("{ck}.period"), required(&ck, c, "period")?, POSITIVE)?;
                out.push(Raw::Table(vec![("height".into(), Raw::Float(h)), ("period".into(), Raw::Float(p))]));
            }
            o.put("bichromatic", Raw::Array(out));
        } else {
            if let Some((n, _)) = w.iter().find(|(n, _)| !["height", "period", "solitary", "order"].contains(&n.as_str())) {
                return fail(&sub(n), "is not a key of a regular wave (an irregular sea needs `spectrum`)");
            }
            o.put("height", Raw::Float(number(&sub("height"), required(key, w, "height")?, NON_NEGATIVE)?));
            o.put("period", Raw::Float(number(&sub("period"), required(key, w, "period")?, POSITIVE)?));
        }
        if let Some(order) = lookup(w, "order") {
            let order = integer(&sub("order"), order, Some(1))?;
            if order > 2 {
                return fail(&sub("order"), format!("must be 1 or 2, got {order}"));
            }
            o.put("order", Raw::Int(order));
        }
        return Ok(o.done());
    }
    for (n, v) in w {
        let value = match n.as_str() {
            "bichromatic" => return fail(&sub(n), "is not a key of a solitary wave or an irregular sea"),
            "spectrum" => Raw::Str(choice(&sub(n), v, &["jonswap", "pierson_moskowitz"])?),
            "solitary" => Raw::Bool(flag(&sub(n), v)?),
            "seed" => Raw::Int(integer(&sub(n), v, Some(0))?),
            "components" | "order" => Raw::Int(integer(&sub(n), v, Some(1))?),
            _ => Raw::Float(number(&sub(n), v, ANY)?),
        };
        o.put(n, value);
    }
    if let (Some(Raw::Str(spectrum)), Some(Raw::Float(tp))) =
        (o.0.iter().find(|(k, _)| k == "spectrum").map(|(_, v)| v.clone()), o.0.iter().find(|(k, _)| k == "tp").map(|(_, v)| v.clone()))
    {
        if tp > 0.0 {
            // WaveSpec::resolve's defaults, written into the resolved scene so that its
            // readers (plot.sea_spectrum) see the components the paddle makes.
            let mut default = |k: &str, v: Raw| {
                if !o.0.iter().any(|(n, _)| n == k) {
                    o.put(k, v);
                }
            };
            if spectrum == "jonswap" {
                default("gamma", Raw::Float(3.3));
            }
            default("seed", Raw::Int(0));
            default("components", Raw::Int(200));
            default("f_min", Raw::Float(0.5 / tp));
            default("f_max", Raw::Float(3.0 / tp));
        }
    }
    Ok(o.done())
}

fn absorbers(v: Option<&Raw>, dom: &Domain) -> R<Vec<Raw>> {
    let mut out = Vec::new();
    for (i, e) in entries("absorber", v)?.iter().enumerate() {
        let k = format!("absorber[{i}]");
        let t = table(&k, e)?;
        known(&k, t, ABSORBER_KEYS)?;
        let lo = number(&format!("{k}.x_min"), required(&k, t, "x_min")?, ANY)?;
        let hi = number(&format!("{k}.x_max"), required(&k, t, "x_max")?, ANY)?;
        dom.check(&format!("{k}.x_min"), &[lo])?;
        dom.check(&format!("{k}.x_max"), &[hi])?;
        if hi <= lo {
            return fail(&format!("{k}.x_max"), format!("must be > x_min, got {} (x_min {})", float_text(hi), float_text(lo)));
        }
        let mut o = Out::default();
        o.put("x_min", Raw::Float(lo));
        o.put("x_max", Raw::Float(hi));
        if let Some(s) = lookup(t, "strength") {
            o.put("strength", Raw::Float(number(&format!("{k}.strength"), s, POSITIVE)?));
        }
        out.push(o.done());
    }
    Ok(out)
}

/// Rotation matrix (row major, D x D) of a 2D angle or a 3D unit quaternion `[w, x, y, z]`.
fn rotation(d: usize, angle: f64, q: &[f64]) -> Vec<Vec<f64>> {
    if d == 2 {
        let (s, c) = angle.sin_cos();
        return vec![vec![c, -s], vec![s, c]];
    }
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    vec![
        vec![1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        vec![2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        vec![2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// A body's shape as resolved, for its extent.
enum Shape {
    Box(Vec<f64>),
    Ball(f64),
    Polygon(Vec<Vec<f64>>),
    Mesh,
}

/// A body's bounding box as offsets from its centre (rotated) and its bounding radius; None for a mesh.
fn extent(shape: &Shape, d: usize, rot: &[Vec<f64>]) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    match shape {
        Shape::Box(size) => {
            let h: Vec<f64> = size.iter().map(|s| 0.5 * s).collect();
            let e: Vec<f64> = (0..d).map(|i| (0..d).map(|j| rot[i][j].abs() * h[j]).sum()).collect();
            let r = h.iter().fold(0.0f64, |a, &x| a.hypot(x));
            Some((e.iter().map(|x| -x).collect(), e, r))
        }
        Shape::Ball(r) => Some((vec![-r; d], vec![*r; d], *r)),
        Shape::Polygon(p) => {
            let c = polygon_centroid(p);
            let (mut lo, mut hi, mut r) = (vec![f64::INFINITY; 2], vec![f64::NEG_INFINITY; 2], 0.0f64);
            for v in p {
                let rel = [v[0] - c[0], v[1] - c[1]];
                r = r.max(rel[0].hypot(rel[1]));
                for i in 0..2 {
                    let t = rot[i][0] * rel[0] + rot[i][1] * rel[1];
                    lo[i] = lo[i].min(t);
                    hi[i] = hi[i].max(t);
                }
            }
            Some((lo, hi, r))
        }
        Shape::Mesh => None,
    }
}

fn friction(key: &str, v: &Raw, solids: &[String]) -> R<Raw> {
    let t = table(key, v)?;
    known(key, t, FRICTION_KEYS)?;
    let against = required(key, t, "against")?;
    let name = match against {
        Raw::Str(s) if solids.contains(s) => s.clone(),
        _ => {
            let have = if solids.is_empty() { "none".to_string() } else { solids.join(", ") };
            return fail(&format!("{key}.against"), format!("no [[solid]] named {} (solids: {have})", against.text()));
        }
    };
    let mu_s = number(&format!("{key}.static"), required(key, t, "static")?, NON_NEGATIVE)?;
    let mu_d = number(&format!("{key}.dynamic"), required(key, t, "dynamic")?, NON_NEGATIVE)?;
    if mu_d > mu_s {
        return fail(&format!("{key}.dynamic"), format!("must be <= static ({}), got {}", float_text(mu_s), float_text(mu_d)));
    }
    let threshold = number_or(&format!("{key}.threshold_velocity"), lookup(t, "threshold_velocity"), super::default_threshold_velocity(), POSITIVE)?;
    Ok(Raw::Table(vec![
        ("against".into(), Raw::Str(name)),
        ("static".into(), Raw::Float(mu_s)),
        ("dynamic".into(), Raw::Float(mu_d)),
        ("threshold_velocity".into(), Raw::Float(threshold)),
    ]))
}

/// One body, resolved, with its centre and bounding radius (None for a mesh) for the overlap check.
fn body(i: usize, t: &[(String, Raw)], d: usize, dom: &Domain, solids: &[String], used: &mut Vec<(String, String)>) -> R<(Raw, String, Vec<f64>, Option<f64>)> {
    let entry = format!("body[{i}]");
    known(&entry, t, BODY_KEYS)?;
    let n = name(&format!("{entry}.name"), required(&entry, t, "name")?, used)?;
    used.push((n.clone(), entry));
    let key = format!("body.{n}");
    let k = |s: &str| format!("{key}.{s}");
    let what = format!("(dimension {d})");
    let mut o = Out::default();
    o.put("name", Raw::Str(n.clone()));
    let shape_key = one_of(&key, t, BODY_SHAPES)?;
    let value = lookup(t, shape_key).expect("one_of found it");
    let shape = match shape_key {
        "box" => {
            let bx = table(&k("box"), value)?;
            known(&k("box"), bx, BODY_BOX_KEYS)?;
            let size = vector(&k("box.size"), required(&k("box"), bx, "size")?, d, &what)?;
            for (j, &s) in size.iter().enumerate() {
                number(&k(&format!("box.size[{j}]")), &Raw::Float(s), POSITIVE)?;
            }
            o.put("box", Raw::Table(vec![("size".into(), numbers(&size))]));
            Shape::Box(size)
        }
        "circle" | "sphere" => {
            if (shape_key == "circle") != (d == 2) {
                let (only, other) = if d == 3 { ("2D", "sphere") } else { ("3D", "circle") };
                return fail(&k(shape_key), format!("{shape_key}s are {only} only (dimension {d}): use {other}"));
            }
            let ball = table(&k(shape_key), value)?;
            known(&k(shape_key), ball, BALL_KEYS)?;
            let r = number(&k(&format!("{shape_key}.radius")), required(&k(shape_key), ball, "radius")?, POSITIVE)?;
            o.put(shape_key, Raw::Table(vec![("radius".into(), Raw::Float(r))]));
            Shape::Ball(r)
        }
        "polygon" => {
            let p = polygon(&k("polygon"), value, d, None)?;
            o.put("polygon", polygon_raw(&p));
            Shape::Polygon(p)
        }
        _ => {
            if d != 3 {
                return fail(&k("mesh"), "meshes are 3D only (dimension 2): use polygon");
            }
            o.put("mesh", Raw::Str(file(&k("mesh"), value)?));
            Shape::Mesh
        }
    };
    let center = vector(&k("center"), required(&key, t, "center")?, d, &what)?;
    o.put("center", numbers(&center));
    let m = one_of(&key, t, &["density", "mass"])?;
    o.put(m, Raw::Float(number(&k(m), lookup(t, m).unwrap(), POSITIVE)?));
    let zeros = |n: usize| Raw::Array(vec![Raw::Float(0.0); n]);
    o.put("velocity", numbers(&vector(&k("velocity"), lookup(t, "velocity").unwrap_or(&zeros(d)), d, &what)?));
    let w_len = if d == 2 { 1 } else { 3 };
    let w = match lookup(t, "angular_velocity") {
        None => zeros(w_len),
        // A 2D body's one rate may be given as a number.
        Some(x @ (Raw::Int(_) | Raw::Float(_))) if d == 2 => Raw::Array(vec![x.clone()]),
        Some(x) => x.clone(),
    };
    o.put("angular_velocity", numbers(&vector(&k("angular_velocity"), &w, w_len, if d == 2 { "(2D: [w] rad/s)" } else { "[wx, wy, wz] (3D)" })?));
    let (angle, q) = if d == 2 {
        if lookup(t, "orientation").is_some() {
            return fail(&k("orientation"), "not used in 2D: a 2D body takes angle");
        }
        let angle = number_or(&k("angle"), lookup(t, "angle"), 0.0, ANY)?;
        o.put("angle", Raw::Float(angle));
        (angle, vec![1.0, 0.0, 0.0, 0.0])
    } else {
        if lookup(t, "angle").is_some() {
            return fail(&k("angle"), "not used in 3D: a 3D body takes orientation = [w, x, y, z]");
        }
        let q = vector(&k("orientation"), lookup(t, "orientation").unwrap_or(&numbers(&[1.0, 0.0, 0.0, 0.0])), 4, "[w, x, y, z]")?;
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            return fail(&k("orientation"), "must be a non-zero quaternion [w, x, y, z], got [0, 0, 0, 0]");
        }
        let q: Vec<f64> = q.iter().map(|x| x / norm).collect();
        o.put("orientation", numbers(&q));
        (0.0, q)
    };
    let allowed = dofs_of(d);
    let dofs = match lookup(t, "dofs") {
        None => allowed.iter().map(|s| Raw::Str(s.to_string())).collect(),
        Some(Raw::Array(a)) => a.clone(),
        Some(v) => return fail(&k("dofs"), format!("expected an array of {}, {}", quoted(allowed), v.got())),
    };
    for (j, f) in dofs.iter().enumerate() {
        choice(&k(&format!("dofs[{j}]")), f, allowed)?;
        if dofs[..j].contains(f) {
            return fail(&k(&format!("dofs[{j}]")), format!("{} is listed twice", f.text()));
        }
    }
    o.put("dofs", Raw::Array(dofs));
    if let Some(f) = lookup(t, "friction") {
        o.put("friction", friction(&k("friction"), f, solids)?);
    }
    o.put("force", numbers(&vector(&k("force"), lookup(t, "force").unwrap_or(&zeros(d)), d, &what)?));
    o.put("coupling", Raw::Str(choice_or(&k("coupling"), lookup(t, "coupling"), "implicit", &["implicit", "explicit"])?));
    let ext = extent(&shape, d, &rotation(d, angle, &q));
    if let Some((lo, hi, _)) = &ext {
        let lo: Vec<f64> = center.iter().zip(lo).map(|(c, e)| c + e).collect();
        let hi: Vec<f64> = center.iter().zip(hi).map(|(c, e)| c + e).collect();
        if (0..d).any(|a| lo[a] < dom.lo[a] - dom.eps || hi[a] > dom.hi[a] + dom.eps) {
            let span = |v: &[f64]| format!("[{}]", v.iter().map(|x| general(*x, 6)).collect::<Vec<_>>().join(", "));
            return fail(
                &k("center"),
                format!(
                    "the body about {} spans {} to {}, outside the domain (min {}, max {})",
                    numbers_text(&center),
                    span(&lo),
                    span(&hi),
                    numbers_text(&dom.lo),
                    numbers_text(&dom.hi)
                ),
            );
        }
    }
    Ok((o.done(), n, center, ext.map(|e| e.2)))
}

fn bodies(v: Option<&Raw>, d: usize, dom: &Domain, solids: &[String], used: &mut Vec<(String, String)>) -> R<Vec<Raw>> {
    let mut out = Vec::new();
    // Bounding circles/spheres must not meet: conservative, so close-packed boxes are refused too.
    let mut spheres: Vec<(String, Vec<f64>, f64)> = Vec::new();
    for (i, e) in entries("body", v)?.iter().enumerate() {
        let t = table(&format!("body[{i}]"), e)?;
        let (b, n, c, r) = body(i, t, d, dom, solids, used)?;
        if let Some(r) = r {
            for (other, co, ro) in &spheres {
                let gap = c.iter().zip(co).fold(0.0f64, |a, (x, y)| a.hypot(x - y));
                if gap < ro + r - dom.eps {
                    return fail(
                        &format!("body.{n}"),
                        format!(
                            "overlaps body '{other}': centres {} m apart, less than the sum of their bounding radii {} + {} m",
                            general(gap, 6),
                            general(*ro, 6),
                            general(r, 6)
                        ),
                    );
                }
            }
            spheres.push((n, c, r));
        }
        out.push(b);
    }
    Ok(out)
}

fn output(v: Option<&Raw>) -> R<Raw> {
    let empty = Raw::Table(Vec::new());
    let t = table("output", v.unwrap_or(&empty))?;
    known("output", t, OUTPUT_KEYS)?;
    let frames = lookup(t, "frames").map_or(Ok(false), |v| flag("output.frames", v))?;
    let mut o = Out::default();
    o.put("interval", Raw::Float(number_or("output.interval", lookup(t, "interval"), super::default_interval(), POSITIVE)?));
    o.put("frames", Raw::Bool(frames));
    // Checkpoints are off unless asked for; the resolved scene then names neither key.
    let (interval, keep) = (lookup(t, "checkpoint_interval"), lookup(t, "checkpoint_keep"));
    if interval.is_some() || keep.is_some() {
        if let Some(c) = interval {
            o.put("checkpoint_interval", Raw::Float(number("output.checkpoint_interval", c, POSITIVE)?));
        }
        let keep = keep.map_or(Ok(super::default_checkpoint_keep() as i128), |v| integer("output.checkpoint_keep", v, Some(1)))?;
        o.put("checkpoint_keep", Raw::Int(keep));
    }
    Ok(o.done())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_as_python_writes_them() {
        for (x, s) in [
            (0.0, "0.0"),
            (-0.01, "-0.01"),
            (1e-8, "1e-08"),
            (1.5, "1.5"),
            (5.0, "5.0"),
            (1e16, "1e+16"),
            (123456.0, "123456.0"),
            (0.0001, "0.0001"),
            (2.5e-5, "2.5e-05"),
        ] {
            assert_eq!(float_text(x), s);
        }
        for (x, p, s) in [(6.4e7, 3, "6.4e+07"), (5e7, 1, "5e+07"), (0.25, 6, "0.25"), (2.2520815, 6, "2.25208"), (-0.13333333, 6, "-0.133333"), (0.0, 6, "0")]
        {
            assert_eq!(general(x, p), s);
        }
    }

    #[test]
    fn an_unknown_key_names_the_nearest_known_one() {
        let t = vec![("dxx".to_string(), Raw::Int(1))];
        let e = known("simulation", &t, SIMULATION_KEYS).unwrap_err().to_string();
        assert_eq!(e, "simulation.dxx: unknown key (did you mean 'dx'?)");
    }

    /// Each table of the key tree is a key of its parent table, every
    /// section has its table, and the arrays of tables are the `[[...]]` ones.
    #[test]
    fn the_key_tree_has_every_table_under_its_parent() {
        let path_of = |p: &str, k: &str| if p.is_empty() { k.to_string() } else { format!("{p}.{k}") };
        for (path, _, _) in SCENE_TABLES.iter().filter(|t| !t.0.is_empty()) {
            let (parent, key) = path.rsplit_once('.').unwrap_or(("", path));
            let keys = SCENE_TABLES.iter().find(|t| t.0 == parent).unwrap_or_else(|| panic!("{path}: no parent {parent:?}")).2;
            assert!(keys.contains(&key), "{path}: {key} is not a key of {parent:?}");
        }
        for k in SECTIONS {
            assert!(SCENE_TABLES.iter().any(|t| t.0 == path_of("", k)), "{k}: no table");
        }
        let arrays: Vec<&str> = SCENE_TABLES.iter().filter(|t| t.1 == TableKind::Array).map(|t| t.0).collect();
        assert_eq!(arrays, ["fluid.region", "solid", "paddle", "absorber", "body", "gauge", "probe"]);
    }
}
