//! Checkpoints: the whole state that the next step reads, in a versioned
//! binary format, so that a run resumed from one continues bit for bit as
//! the unbroken run would have.
//!
//! A file is a 32-byte header, `PICINCKP`, the format version (u32), the
//! dimension (u32), the payload's length (u64) and its FNV-1a 64 hash (u64),
//! then the payload: the resolved scene (JSON), the caller's metadata (a
//! string the core does not read) and the state, every `f64` as its raw bits
//! (little endian), every array with its length first. Each type that holds
//! state writes and reads its own part ([`State`]), beside its definition.
//!
//! Files are written atomically ([`write_atomically`]): to a temporary file
//! in the same folder, flushed to disk, then renamed over the target, so a
//! write cut off half way leaves the temporary file, never a half checkpoint
//! under the final name.

use nalgebra::SMatrix;
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// First bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"PICINCKP";
/// Version of the payload's layout; bumped whenever the state changes shape.
pub const FORMAT_VERSION: u32 = 1;
const HEADER_LEN: usize = 32;

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The bytes are not a checkpoint, or not one this version reads.
    #[error("not a readable checkpoint: {0}")]
    Format(String),
    /// Shorter than its header says, or its hash does not match: cut off or damaged.
    #[error("damaged checkpoint: {0}")]
    Damaged(String),
    /// The checkpoint was written for another scene.
    #[error("the scene does not match the checkpoint's: {0}")]
    SceneMismatch(String),
}

/// FNV-1a, 64 bit: enough to tell a damaged file from a sound one (not a
/// defence against deliberate tampering).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Serialises state into a payload.
#[derive(Default)]
pub struct Encoder {
    buf: Vec<u8>,
}

impl Encoder {
    /// An unsigned integer.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A float, as its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    /// A flag.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }

    /// A length or index.
    pub fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }

    /// One fixed-size vector or matrix.
    pub fn matrix<const R: usize, const C: usize>(&mut self, m: &SMatrix<f64, R, C>) {
        m.as_slice().iter().for_each(|&c| self.f64(c));
    }

    /// A UTF-8 string, its length first.
    pub fn str(&mut self, s: &str) {
        self.usize(s.len());
        self.buf.extend_from_slice(s.as_bytes());
    }

    /// Floats, the count first.
    pub fn f64s(&mut self, v: &[f64]) {
        self.usize(v.len());
        self.buf.reserve(8 * v.len());
        v.iter().for_each(|x| self.buf.extend_from_slice(&x.to_bits().to_le_bytes()));
    }

    /// Flags, the count first.
    pub fn bools(&mut self, v: &[bool]) {
        self.usize(v.len());
        self.buf.extend(v.iter().map(|&b| b as u8));
    }

    /// Indices, the count first.
    pub fn usizes(&mut self, v: &[usize]) {
        self.usize(v.len());
        v.iter().for_each(|&x| self.usize(x));
    }

    /// Fixed-size vectors or matrices, the count first.
    pub fn matrices<const R: usize, const C: usize>(&mut self, v: &[SMatrix<f64, R, C>]) {
        self.usize(v.len());
        self.buf.reserve(8 * R * C * v.len());
        v.iter().for_each(|m| m.as_slice().iter().for_each(|&c| self.f64(c)));
    }

    /// The whole file: header and payload.
    pub fn finish(self, dimension: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN + self.buf.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(dimension as u32).to_le_bytes());
        out.extend_from_slice(&(self.buf.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(&self.buf).to_le_bytes());
        out.extend_from_slice(&self.buf);
        out
    }
}

/// Reads a payload back in the order it was written.
pub struct Decoder<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Decoder<'a> {
    /// Check the header, the length and the hash of a whole file; returns
    /// the dimension and a decoder at the start of the payload.
    pub fn open(file: &'a [u8]) -> Result<(usize, Self), CheckpointError> {
        if file.len() < HEADER_LEN || &file[..8] != MAGIC {
            return Err(CheckpointError::Format("no picin checkpoint header".into()));
        }
        let word = |at: usize| u32::from_le_bytes(file[at..at + 4].try_into().expect("4 bytes"));
        let long = |at: usize| u64::from_le_bytes(file[at..at + 8].try_into().expect("8 bytes"));
        let version = word(8);
        if version != FORMAT_VERSION {
            return Err(CheckpointError::Format(format!("format version {version}, this picin reads version {FORMAT_VERSION}")));
        }
        let dimension = word(12) as usize;
        let (len, hash) = (long(16), long(24));
        let payload = &file[HEADER_LEN..];
        if payload.len() as u64 != len {
            return Err(CheckpointError::Damaged(format!("{} bytes of payload where the header says {len} (cut off?)", payload.len())));
        }
        if fnv1a(payload) != hash {
            return Err(CheckpointError::Damaged("the payload's hash does not match the header's".into()));
        }
        Ok((dimension, Decoder { data: payload, pos: 0 }))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        if self.data.len() - self.pos < n {
            return Err(CheckpointError::Format("the payload ends early (written by another layout?)".into()));
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// An unsigned integer.
    pub fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }

    /// A float.
    pub fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }

    /// A flag.
    pub fn bool(&mut self) -> Result<bool, CheckpointError> {
        match self.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(CheckpointError::Format(format!("flag byte {b}"))),
        }
    }

    /// A length or index.
    pub fn usize(&mut self) -> Result<usize, CheckpointError> {
        let v = self.u64()?;
        usize::try_from(v).map_err(|_| CheckpointError::Format(format!("index {v} too large")))
    }

    /// A count, checked against what the rest of the payload can hold.
    fn count(&mut self, item_bytes: usize) -> Result<usize, CheckpointError> {
        let n = self.usize()?;
        if n.checked_mul(item_bytes).is_none_or(|b| b > self.data.len() - self.pos) {
            return Err(CheckpointError::Format(format!("an array of {n} items does not fit in the payload")));
        }
        Ok(n)
    }

    /// A UTF-8 string.
    pub fn str(&mut self) -> Result<String, CheckpointError> {
        let n = self.count(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| CheckpointError::Format("a string is not UTF-8".into()))
    }

    /// Floats.
    pub fn f64s(&mut self) -> Result<Vec<f64>, CheckpointError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// Flags.
    pub fn bools(&mut self) -> Result<Vec<bool>, CheckpointError> {
        let n = self.count(1)?;
        (0..n).map(|_| self.bool()).collect()
    }

    /// Indices.
    pub fn usizes(&mut self) -> Result<Vec<usize>, CheckpointError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.usize()).collect()
    }

    /// Fixed-size vectors or matrices.
    pub fn matrices<const R: usize, const C: usize>(&mut self) -> Result<Vec<SMatrix<f64, R, C>>, CheckpointError> {
        let n = self.count(8 * R * C)?;
        (0..n)
            .map(|_| {
                let mut m = SMatrix::<f64, R, C>::zeros();
                for c in m.as_mut_slice() {
                    *c = self.f64()?;
                }
                Ok(m)
            })
            .collect()
    }

    /// One fixed-size vector or matrix.
    pub fn matrix<const R: usize, const C: usize>(&mut self) -> Result<SMatrix<f64, R, C>, CheckpointError> {
        let mut m = SMatrix::<f64, R, C>::zeros();
        for c in m.as_mut_slice() {
            *c = self.f64()?;
        }
        Ok(m)
    }

    /// Floats into `dst`, which must have the stored length (set by the
    /// grid or the scene): a different one means another scene.
    pub fn f64s_into(&mut self, what: &str, dst: &mut Vec<f64>) -> Result<(), CheckpointError> {
        let v = self.f64s()?;
        same_len(what, v.len(), dst.len())?;
        *dst = v;
        Ok(())
    }

    /// True once every byte has been read.
    pub fn at_end(&self) -> bool {
        self.pos == self.data.len()
    }
}

/// A stored array's length must be the one the scene gives.
pub fn same_len(what: &str, stored: usize, expected: usize) -> Result<(), CheckpointError> {
    if stored != expected {
        return Err(CheckpointError::SceneMismatch(format!("{what}: {stored} entries stored, the scene has {expected}")));
    }
    Ok(())
}

/// State that a checkpoint carries: written and read in the same order.
pub trait State {
    /// Append this state.
    fn save(&self, e: &mut Encoder);
    /// Overwrite this state (built from the same scene) with the stored one.
    fn load(&mut self, d: &mut Decoder<'_>) -> Result<(), CheckpointError>;
}

/// Write `bytes` to `path` so that `path` holds either its old content or all
/// of `bytes`, never part: a temporary file beside it, flushed to disk, then
/// renamed over it, and the folder flushed so that the rename itself lasts.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    fn io(p: &Path) -> impl Fn(std::io::Error) -> CheckpointError + '_ {
        move |source| CheckpointError::Io { path: p.display().to_string(), source }
    }
    let name = path.file_name().ok_or_else(|| CheckpointError::Io { path: path.display().to_string(), source: std::io::Error::other("not a file path") })?;
    let tmp = path.with_file_name(format!("{}.tmp", name.to_string_lossy()));
    let mut f = File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // Directories cannot be opened for syncing on every platform; where they cannot, the rename stands unsynced.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Read a whole checkpoint file.
pub fn read_file(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    std::fs::read(path).map_err(|source| CheckpointError::Io { path: path.display().to_string(), source })
}

/// The first key path at which two JSON values differ; None when equal.
pub fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(u), Some(v)) => first_difference(u, v).map(|p| if p.is_empty() { k.clone() } else { format!("{k}.{p}") }),
                _ => Some(k.clone()),
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (u, v))| first_difference(u, v).map(|p| if p.is_empty() { format!("[{i}]") } else { format!("[{i}].{p}") })),
        _ if a == b => None,
        _ => Some(String::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<u8> {
        let mut e = Encoder::default();
        e.str("scene");
        e.f64s(&[0.1, -0.0, f64::MIN_POSITIVE, 1e300, f64::NAN]);
        e.bools(&[true, false]);
        e.usizes(&[3, usize::MAX]);
        e.matrices(&[nalgebra::Vector2::new(1.0 / 3.0, 2.0)]);
        e.finish(2)
    }

    #[test]
    fn a_payload_round_trips_bit_for_bit() {
        let file = sample();
        let (dim, mut d) = Decoder::open(&file).expect("sound");
        assert_eq!(dim, 2);
        assert_eq!(d.str().unwrap(), "scene");
        let f = d.f64s().unwrap();
        let bits: Vec<u64> = f.iter().map(|x| x.to_bits()).collect();
        let want: Vec<u64> = [0.1, -0.0, f64::MIN_POSITIVE, 1e300, f64::NAN].iter().map(|x: &f64| x.to_bits()).collect();
        assert_eq!(bits, want);
        assert_eq!(d.bools().unwrap(), vec![true, false]);
        assert_eq!(d.usizes().unwrap(), vec![3, usize::MAX]);
        let v: Vec<nalgebra::Vector2<f64>> = d.matrices().unwrap();
        assert_eq!(v[0][0].to_bits(), (1.0f64 / 3.0).to_bits());
        assert!(d.at_end());
    }

    #[test]
    fn a_cut_off_or_damaged_file_is_refused() {
        let file = sample();
        for n in [0, 7, HEADER_LEN - 1, HEADER_LEN, file.len() - 1] {
            let e = Decoder::open(&file[..n]).err().expect("refused");
            eprintln!("first {n} of {} bytes: {e}", file.len());
        }
        for at in [HEADER_LEN, file.len() / 2, file.len() - 1] {
            let mut bad = file.clone();
            bad[at] ^= 0x10;
            let e = Decoder::open(&bad).err().expect("refused");
            assert!(matches!(e, CheckpointError::Damaged(_)), "byte {at}: {e}");
        }
        let mut other = file.clone();
        other[8] = 99;
        assert!(matches!(Decoder::open(&other), Err(CheckpointError::Format(_))));
    }

    #[test]
    fn an_atomic_write_leaves_the_old_file_until_the_new_one_is_whole() {
        let dir = std::env::temp_dir().join(format!("picin-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.bin");
        write_atomically(&path, b"old").unwrap();
        // A write cut off half way is a partial temporary file: the target is untouched.
        std::fs::write(dir.join("c.bin.tmp"), b"ne").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        write_atomically(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(!dir.join("c.bin.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_first_difference_of_two_scenes_is_named() {
        let a: serde_json::Value = serde_json::json!({"simulation": {"dx": 0.1, "cfl": 0.5}, "body": [{"name": "b", "density": 500.0}]});
        let mut b = a.clone();
        assert_eq!(first_difference(&a, &b), None);
        b["body"][0]["density"] = serde_json::json!(600.0);
        assert_eq!(first_difference(&a, &b).as_deref(), Some("body.[0].density"));
        b = a.clone();
        b["simulation"]["dx"] = serde_json::json!(0.05);
        assert_eq!(first_difference(&a, &b).as_deref(), Some("simulation.dx"));
    }
}
