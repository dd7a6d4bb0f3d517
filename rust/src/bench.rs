//! What the benchmarks hold a step against (`picin-bench`, `benchmarks/bench.py`):
//! the machine's own memory bandwidth, measured in the same run, and the bytes a
//! step must move per particle, so that a speed is also a fraction of the
//! memory-traffic bound, which holds across machines where seconds do not.

use rayon::prelude::*;
use std::time::Instant;

/// Best of `repeats` STREAM triads `a = b + s c` over arrays of `len` f64 on
/// `threads` threads (0: all cores), in bytes per second, counting 24 bytes an
/// element as STREAM does (two reads and a write; the write-allocate read is not
/// counted). Take `len` well beyond the last-level cache (2^25 = 256 MiB an array).
pub fn stream_triad(len: usize, threads: usize, repeats: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let chunk = 1 << 16;
        let mut a = vec![0.0f64; len];
        let b = vec![1.0f64; len];
        let mut c = vec![2.0f64; len];
        // Touch every page on the threads that will use it.
        a.par_chunks_mut(chunk).for_each(|x| x.fill(0.5));
        c.par_chunks_mut(chunk).for_each(|x| x.fill(2.0));
        let s = 3.0;
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let t0 = Instant::now();
            a.par_chunks_mut(chunk).zip(b.par_chunks(chunk)).zip(c.par_chunks(chunk)).for_each(|((a, b), c)| {
                for ((a, &b), &c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + s * c;
                }
            });
            best = best.min(t0.elapsed().as_secs_f64());
        }
        assert!(a[len / 2] == 7.0, "the triad ran");
        24.0 * len as f64 / best
    })
}

/// Bytes per particle that a step must stream through memory for its particle
/// arrays (`D` f64 each of position, velocity and the velocity read at the
/// particle), at one pass per phase over each array it reads or writes:
/// advect reads the position and the read velocity and writes the position (3 D);
/// the sort reads the position, writes a 4-byte cell index and a 4-byte order,
/// and reads and writes position and velocity (5 D + 1); particle-to-grid reads
/// position and velocity (2 D); the volume fraction reads the position (D);
/// grid-to-particle reads position and velocity and writes velocity and the read
/// velocity (4 D). 15 D + 1 f64: 248 bytes in 2D, 368 in 3D. The grid's passes
/// are not counted (they scale with the cells, not the particles, and a solver
/// may skip the air), so this is the floor a particle-step cannot go below.
pub fn particle_bytes_per_step(dimension: usize) -> f64 {
    8.0 * (15 * dimension + 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_triad_measures_a_finite_bandwidth() {
        let bw = stream_triad(1 << 20, 1, 2);
        assert!(bw.is_finite() && bw > 1e8, "{bw}");
    }

    #[test]
    fn the_particle_traffic_follows_the_dimension() {
        assert_eq!(particle_bytes_per_step(2), 248.0);
        assert_eq!(particle_bytes_per_step(3), 368.0);
    }
}
