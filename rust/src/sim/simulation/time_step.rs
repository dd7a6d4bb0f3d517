//! Step 1, the step size: the CFL step under the held particle speed and
//! the fastest wall, capped by the output interval and landing on each
//! output time; the loops that take steps to a time or a count.

use super::{SimError, Simulation};
use crate::fluid::transfer::flip_ratio_for_step;
use crate::sim::plan::{Integrator, PicShare};
use rayon::prelude::*;
use std::time::Instant;

/// Factor by which the speed that sets the step may fall per step. A step
/// that follows the instantaneous largest speed swings twice per sloshing
/// period (fastest through the level, slowest at the turning points), and
/// a symplectic-Euler step whose size is modulated at twice the oscillation's
/// frequency pumps its energy at first order in dt (`cases/stiff/long_sloshing.toml`:
/// the sloshing energy rose to 1.05 of its initial value in 40 s at cfl 0.5
/// and to 3.0 at cfl 1; held, it decays slowly at either, with 1-2% more steps
/// there and 10% more on the caisson). Counted in steps, the hold is too short at
/// dx = 0.01 m, where the same sloshing gains 7% (BENCHMARKS.md "Long runs").
pub(super) const SPEED_HOLD: f64 = 0.99;

impl<const D: usize> Simulation<D> {
    /// Largest particle speed; NaN if any speed is NaN (`f64::max` would drop it).
    pub(super) fn measure_max_speed(&self) -> f64 {
        let nan_max = |a: f64, b: f64| if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) };
        self.particles.vel.par_iter().map(|v| v.norm()).reduce(|| 0.0, nan_max)
    }

    /// The CFL step: `cfl dx / (u_max + sqrt(|g| dx))`; the gravity term
    /// bounds the step in still water and covers acceleration within a step.
    /// `u_max` is the held speed (see [`SPEED_HOLD`]), so the step shrinks at
    /// once when the flow speeds up and grows back by at most about 1% a step.
    pub(super) fn stable_dt(&self) -> f64 {
        self.cfl_step().min(self.plan.step.output_interval)
    }

    /// The CFL step without the output interval's cap.
    fn cfl_step(&self) -> f64 {
        let dx = self.grid.dx;
        let walls = self.structure.max_speed(&self.grid);
        let speed = self.held_speed.max(walls) + (self.gravity.norm() * dx).sqrt();
        self.plan.step.cfl * dx / speed.max(1e-12)
    }

    /// Step until `t_end`, landing exactly on it.
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), SimError> {
        self.advance_toward(t_end, None).map(|_| ())
    }

    /// Step toward `t_end` for at most about `budget` of wall time (None: no
    /// limit); true once `t_end` is reached. Lets a caller check for an
    /// interrupt between slices of a long interval.
    pub fn advance_toward(&mut self, t_end: f64, budget: Option<std::time::Duration>) -> Result<bool, SimError> {
        let started = Instant::now();
        let reached = |sim: &Self| sim.time >= t_end - 1e-12 * t_end.max(1.0);
        self.pool_install(|sim| {
            while !reached(sim) {
                if budget.is_some_and(|b| started.elapsed() >= b) {
                    return Ok(false);
                }
                let mut dt = sim.stable_dt();
                let left = t_end - sim.time;
                if dt >= left {
                    dt = left;
                } else if 2.0 * dt > left {
                    // Two even steps rather than one full and one sliver.
                    dt = 0.5 * left;
                }
                sim.step_here(dt)?;
                if reached(sim) {
                    sim.time = t_end;
                }
            }
            Ok(true)
        })
    }

    /// `n` steps of the stable size, landing on no particular time: the
    /// benchmarks' fixed amount of work.
    pub fn advance_steps(&mut self, n: usize) -> Result<(), SimError> {
        self.pool_install(|sim| {
            for _ in 0..n {
                let dt = sim.stable_dt();
                sim.step_here(dt)?;
            }
            Ok(())
        })
    }

    /// How far in time the particles and the carried surface move in a step
    /// of `dt`, whose kick (gravity, pressure) spans `dt`. Symplectic Euler:
    /// `dt`. Leapfrog: the mean of the last step and this one (the first
    /// step, `dt`), so that the positions sit half a step off the
    /// velocities. Symplectic Euler is a leapfrog whose drifts and kicks
    /// disagree by half each change of the step, which pumps a wave when
    /// the step swings with it (the held speed, the output times):
    /// `cases/stiff/long_sloshing.toml` with the cubic backtrace gained 3.5%
    /// of its energy in 7 s that way, 0.4% by leapfrog (BENCHMARKS.md
    /// "The step's swing pumped the waves"). At a constant step both agree.
    pub(super) fn drift_for(&self, dt: f64) -> f64 {
        if self.plan.step.integrator == Integrator::Leapfrog && self.last_dt > 0.0 {
            0.5 * (self.last_dt + dt)
        } else {
            dt
        }
    }

    /// The FLIP share of a step of `dt`: `simulation.flip_ratio`, or with
    /// `pic_share = "per_cfl_step"` the ratio of a CFL step's worth
    /// ([`flip_ratio_for_step`]).
    pub(super) fn flip_ratio_for(&self, dt: f64) -> f64 {
        let sim = &self.plan.step;
        if sim.pic_share == PicShare::PerCflStep {
            flip_ratio_for_step(sim.flip_ratio, dt, self.cfl_step())
        } else {
            sim.flip_ratio
        }
    }
}
