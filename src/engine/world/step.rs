//! The time step, as its numbered stages (velocity Verlet, kick–drift–kick):
//!
//! 1. first half kick v(t+Δt/2) = v(t) + F(t)/m·Δt/2 (and the walls' own kicks and paths);
//! 2. drift x(t+Δt) = x(t) + v(t+Δt/2)·Δt;
//! 3. the neighbour list, rebuilt only when something may have moved half the skin;
//! 4. forces at x(t+Δt) with the half-step velocities: (a) the walls' contacts, (b) the pairs,
//!    (c) gravity and (d) the stress-controlled walls' accelerations;
//! 5. second half kick v(t+Δt) = v(t+Δt/2) + F(t+Δt)/m·Δt/2;
//! 6. bookkeeping (work put in) and the blow-up checks.
//!
//! A [`Plan`], chosen in one place ([`World::plan`]), says how a step runs them: whether the
//! previous step's second half kick is still due (and joins this step's first), whether this
//! step's is left to the next, and whether stages 1, 2, 4a and 4b run as one sweep over the blocks
//! ([`crate::engine::fast::sweep`]). Every plan gives the same numbers.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec2;
use rayon::prelude::*;

use crate::dispatch_law;
use crate::engine::blocks::{self, PairState};
use crate::engine::diagnostics::{Diagnosis, Failure};
use crate::engine::integrate;
use crate::engine::wall_contacts::{self, WallSide, WallSum};
use crate::model::timestep::Integrator;
use crate::model::walls::{self, WallControl};

use super::{unknown_bounds, World};

/// How one step runs its stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Plan {
    /// The previous step's second half kick is still to be applied (in this step's first pass).
    pending_kick: bool,
    /// This step's second half kick of the particles is left to the next step.
    defer_kick: bool,
    /// Stages 1, 2, 4a and 4b in one sweep, block by block: only where the drift cannot make the
    /// neighbour list stale (stage 3 then has nothing to do before the forces).
    fused: bool,
}

impl World {
    /// Advances the world by one time step Δt.
    pub fn step(&mut self) -> Result<(), Diagnosis> {
        self.advance(false, false)
    }

    /// The plan of a step whose first pass applies the previous step's second half kick when
    /// `pending_kick` and which leaves its own to the next step when `defer_kick`: fused when the
    /// world sweeps, a kick is pending (the sweep joins both kicks) and the drift cannot make
    /// the list stale. Decided after the walls have moved (their offsets bound the skin).
    fn plan(&self, pending_kick: bool, defer_kick: bool) -> Plan {
        let fused = self.sweeps() && pending_kick && self.sweep_keeps_list(self.settings.dt);
        Plan {
            pending_kick,
            defer_kick,
            fused,
        }
    }

    /// One step, its stages in order (see the module doc).
    fn advance(&mut self, pending_kick: bool, defer_kick: bool) -> Result<(), Diagnosis> {
        if self.settings.integrator == Integrator::Predicted {
            return self.advance_predicted(pending_kick, defer_kick);
        }
        let dt = self.settings.dt;
        let rotation = self.begin_step(dt);
        let plan = self.plan(pending_kick, defer_kick);
        let flagged = if plan.fused {
            // 1, 2, 4a, 4b in one sweep; 4c–d.
            self.swept_stages(plan, rotation)
        } else {
            // 1–2.
            let max_speed2 = self.kick_and_drift(plan, rotation);
            // 3.
            if self.neighbours_stale() {
                self.rebuild_neighbours();
            }
            // 4a–d.
            let flagged = self.compute_forces(!plan.defer_kick);
            self.keep_bounds(plan, max_speed2);
            flagged
        };
        self.torque_stale |= rotation;
        // 5.
        if !plan.defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        self.kick_walls(dt);
        // 6. Bookkeeping and blow-up checks (a run that stops has full-step velocities).
        self.account_work(dt);
        let checked = self.check_overlaps(flagged);
        if checked.is_err() && plan.defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        checked
    }

    /// What every scheme's step does first: stale torques cleared when nothing rotates, the
    /// walls' stages 1–2 (stress walls kick, driven walls follow their path), the clock
    /// advanced. Returns whether the particles rotate.
    pub(super) fn begin_step(&mut self, dt: f64) -> bool {
        let rotation = self.rotating();
        if !rotation && self.torque_stale {
            self.particles.torque.iter_mut().for_each(|t| *t = 0.0);
            self.torque_stale = false;
        }
        self.kick_walls(dt);
        self.move_walls(dt);
        self.time = self.time_at(self.step + 1);
        self.step += 1;
        rotation
    }

    /// Stages 1 and 2 in one pass over the particles (which also clears F for stage 4): the
    /// first half kick — two when the previous step's second is pending — and the drift.
    /// Returns the largest |v(t+Δt/2)|².
    fn kick_and_drift(&mut self, plan: Plan, rotation: bool) -> f64 {
        let dt = self.settings.dt;
        let kicks = if plan.pending_kick { 2 } else { 1 };
        let max_speed2 = self
            .kernels
            .kick_drift(&mut self.particles, dt, rotation, kicks);
        self.move_bound += max_speed2.sqrt() * dt;
        max_speed2
    }

    /// Stages 1, 2, 4a and 4b as one sweep, block by block, then 4c–d; returns whether a pair
    /// was flagged.
    fn swept_stages(&mut self, plan: Plan, rotation: bool) -> bool {
        let dt = self.settings.dt;
        let kicks = if plan.pending_kick { 2 } else { 1 };
        let out = self.sweep(dt, rotation, kicks, !plan.defer_kick);
        self.swept_steps += 1;
        self.move_bound += out.max_speed2.sqrt() * dt;
        let stale = self.neighbours_stale();
        debug_assert!(!stale, "the sweep's bound ruled a rebuild out");
        self.body_forces_and_wall_accelerations();
        // |F|/m ≤ max|F|·max(1/m) with gravity added after the forces were taken (the sweep's
        // largest |F| includes the walls' contacts, added before the pairs).
        let max_inv_mass = self.last_bounds.2;
        let g = self.settings.gravity.length();
        let accel = out.max_force2.sqrt() * max_inv_mass + g;
        self.last_bounds = (out.max_speed2, accel, max_inv_mass);
        if stale {
            self.rebuild_neighbours();
        }
        out.flagged
    }

    /// After an unfused step: the bounds only a next step of this run that may sweep reads.
    fn keep_bounds(&mut self, plan: Plan, max_speed2: f64) {
        self.last_bounds = if plan.defer_kick && self.sweeps() {
            let p = &self.particles;
            let (accel2, max_inv_mass) = integrate::max_accel2_and_inv_mass(&p.force, &p.inv_mass);
            (max_speed2, accel2.sqrt(), max_inv_mass)
        } else {
            unknown_bounds()
        };
    }

    /// True when this world's steps may sweep: over several blocks, where the sweep pays (one
    /// pass of memory traffic less, and on several threads one barrier less; measured:
    /// benches/LOG.md). One block is in the cache anyway.
    fn sweeps(&self) -> bool {
        self.particles.len() > blocks::BLOCK
    }

    /// True when this step's drift cannot make the neighbour list stale, so stages 1, 2, 4a and 4b
    /// may run as one sweep: the list would be rebuilt when the running bound on the distance
    /// moved exceeds its limit ([`World::neighbours_stale`]), and this step adds at most
    /// max|v(t+Δt/2)|·Δt ≤ (max|v(t−Δt/2)| + Δt·max|F(t)|/m)·Δt (two half kicks of the last
    /// step's forces), with a margin for rounding. Unknown bounds (the first step of a run, a
    /// NaN) say no.
    fn sweep_keeps_list(&self, dt: f64) -> bool {
        let (speed2, accel, _) = self.last_bounds;
        let reach = (self.move_bound + (speed2.sqrt() + dt * accel) * dt) * (1.0 + 1e-6);
        reach.is_finite() && !self.beyond_skin(reach)
    }

    /// Stages 1, 2, 4a and 4b in one sweep ([`crate::engine::fast::sweep`]).
    fn sweep(
        &mut self,
        dt: f64,
        rotation: bool,
        kicks: u32,
        keep_pair_forces: bool,
    ) -> crate::engine::blocks::SweepOutcome {
        let overlap = self.overlap_limits();
        let law = self.law;
        let (arrays, reach) = self.pairs.arrays();
        let blocks = self.particles.len().div_ceil(blocks::BLOCK).max(1);
        let nw = self.walls.len();
        let sides: Vec<WallSide> = self.walls.iter().map(WallSide::of).collect();
        let mut sums = vec![WallSum::default(); blocks * nw];
        let walls = crate::engine::fast::sweep::SweepWalls {
            sides: &sides,
            parts: wall_contacts::split_by_block(&mut self.walls, blocks),
            sums: &mut sums,
        };
        let (p, workspace) = (&mut self.particles, &mut self.workspace);
        let out = dispatch_law!(law, |n, t| crate::engine::fast::sweep::sweep(
            crate::engine::fast::sweep::SweepArgs {
                normal: n,
                tangential: t,
                dt,
                overlap,
                keep_pair_forces,
                rotation,
                kicks,
                encoding: self.kernels.encoding,
            },
            p,
            arrays,
            reach,
            walls,
            workspace
        ));
        if nw > 0 {
            wall_contacts::finish(&mut self.walls, sums.chunks(nw));
        }
        out
    }

    /// The time at step `step` with the current Δt, s.
    pub(super) fn time_at(&self, step: u64) -> f64 {
        self.clock.1 + (step - self.clock.0) as f64 * self.settings.dt
    }

    /// Runs `steps` steps, stopping at the first failure. Bit-identical to calling
    /// [`World::step`] `steps` times; inside the run the second half kick of each step and the
    /// first of the next are applied in one pass over the particles (the same two additions,
    /// one pass of memory traffic less), and — on several threads, over several blocks — on
    /// the steps that cannot need a neighbour rebuild the kicks, the drift and the pair forces
    /// run as one sweep, block by block ([`crate::engine::fast::sweep`]; counted in
    /// [`World::swept_steps`]).
    pub fn run(&mut self, steps: u64) -> Result<(), Diagnosis> {
        self.run_until(steps, &crate::engine::diagnostics::NEVER)
            .map(|_| ())
    }

    /// [`World::run`], ending early at the first step boundary after `stop` is set: returns the
    /// steps taken. The state at the stop is the state after that many single steps, bit for
    /// bit (the step before a stop applies its own second half kick), so a stop costs a run at
    /// most one step's time however long the run was meant to be.
    pub fn run_until(&mut self, steps: u64, stop: &AtomicBool) -> Result<u64, Diagnosis> {
        // On several threads the sweeps' other workers are helpers that stay awake between
        // steps ([`crate::engine::fast::team`]): one per thread beyond this one, at most one per block (as
        // many workers as the sweep uses); a run of a few steps is left to rayon.
        let blocks = self.particles.len().div_ceil(blocks::BLOCK);
        let helpers = match steps >= 8 && self.sweeps() {
            true => rayon::current_num_threads().min(blocks).saturating_sub(1),
            false => 0,
        };
        crate::engine::fast::team::with_team(helpers, || {
            for k in 0..steps {
                let last = k + 1 == steps || stop.load(Ordering::Relaxed);
                self.advance(k > 0, !last)?;
                if last {
                    return Ok(k + 1);
                }
            }
            Ok(0)
        })
    }

    pub(super) fn kick_walls(&mut self, dt: f64) {
        for w in &mut self.walls {
            if w.is_stress_controlled() {
                w.velocity += w.acceleration * 0.5 * dt;
            }
        }
    }

    pub(super) fn move_walls(&mut self, dt: f64) {
        let t_new = self.time_at(self.step + 1);
        for (w, &(u0, t0)) in self.walls.iter_mut().zip(&self.path_origins) {
            match w.prescribed_offset(t_new, u0, t0) {
                Some(u) => {
                    w.velocity = (u - w.offset) / dt;
                    w.offset = u;
                }
                None => w.offset += w.velocity * dt,
            }
        }
    }

    /// Stage 4: all forces, added into the (cleared) force and torque arrays (the walls'
    /// contacts, the pairs, gravity: the sweep's order; in a world of one block the walls after
    /// the pairs); the pair forces
    /// are kept for [`World::outcomes`] when `keep_pair_forces`. Returns true when the pair
    /// loop saw an overlap beyond the limit or a position that is not finite.
    pub(super) fn compute_forces(&mut self, keep_pair_forces: bool) -> bool {
        // A world that may sweep adds its walls' contacts before the pairs, as the sweep does
        // ([`crate::engine::wall_contacts`]); a world of one block never sweeps and adds them after,
        // the order all worlds had before the walls moved into the sweep — so one-block scenes
        // (the paper's 1950 disks) keep their trajectories bit for bit.
        let walls_first = self.sweeps();
        if walls_first {
            self.wall_contacts();
        }
        let flagged = self.pair_forces(keep_pair_forces);
        if !walls_first {
            self.wall_contacts();
        }
        self.body_forces_and_wall_accelerations();
        flagged
    }

    /// The pair loop's overlap limits: (the limit, the limit × the smallest radius).
    pub(super) fn overlap_limits(&mut self) -> (f64, f64) {
        if self.min_radius <= 0.0 || self.min_radius.is_nan() {
            let r = &self.particles.radius;
            self.min_radius = r.iter().cloned().fold(f64::INFINITY, f64::min);
        }
        let limit = self.settings.max_overlap;
        (limit, limit * self.min_radius)
    }

    /// Stage 4b on its own (see [`World::compute_forces`]).
    fn pair_forces(&mut self, keep_pair_forces: bool) -> bool {
        let dt = self.settings.dt;
        let law = self.law;
        let (limit, flag_overlap) = self.overlap_limits();
        // 4b. Pair contacts, block by block in parallel, in a fixed order of additions
        //     (bit-identical for any number of threads, see `forces`).
        let p = &mut self.particles;
        let state = PairState {
            base: 0,
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            radius: &p.radius,
        };
        let (arrays, _) = self.pairs.arrays();
        let (kernels, workspace) = (self.kernels, &mut self.workspace);
        dispatch_law!(law, |n, t| kernels.pair_forces(
            n,
            t,
            state,
            arrays,
            &mut p.force,
            &mut p.torque,
            workspace,
            dt,
            (limit, flag_overlap),
            keep_pair_forces
        ))
    }

    /// Stage 4a on its own (before the pair forces, as the sweep does it, or after them in a
    /// world of one block: [`World::compute_forces`]): the walls' contacts, block by block on
    /// this thread ([`crate::engine::wall_contacts`]). Nothing without walls.
    fn wall_contacts(&mut self) {
        let nw = self.walls.len();
        if nw == 0 {
            return;
        }
        let dt = self.settings.dt;
        let n = self.particles.len();
        let blocks = n.div_ceil(blocks::BLOCK).max(1);
        let sides: Vec<WallSide> = self.walls.iter().map(WallSide::of).collect();
        let mut sums = vec![WallSum::default(); blocks * nw];
        let p = &mut self.particles;
        let mut parts = wall_contacts::split_by_block(&mut self.walls, blocks);
        for (b, (part, sum)) in parts.iter_mut().zip(sums.chunks_mut(nw)).enumerate() {
            let (lo, hi) = (b * blocks::BLOCK, ((b + 1) * blocks::BLOCK).min(n));
            let state = PairState {
                base: lo,
                pos: &p.pos[lo..hi],
                vel: &p.vel[lo..hi],
                omega: &p.omega[lo..hi],
                radius: &p.radius[lo..hi],
            };
            let block = (&mut p.force[lo..hi], &mut p.torque[lo..hi]);
            wall_contacts::block_contacts(&sides, part, state, block, dt, sum);
        }
        drop(parts);
        wall_contacts::finish(&mut self.walls, sums.chunks(nw));
    }

    /// Stages 4c–4d, after all contacts: gravity, the stress-controlled walls' accelerations.
    pub(super) fn body_forces_and_wall_accelerations(&mut self) {
        // 4c. Body force.
        let g = self.settings.gravity;
        if g != DVec2::ZERO {
            let p = &mut self.particles;
            p.force
                .par_iter_mut()
                .zip(p.mass.par_iter())
                .with_min_len(4096)
                .for_each(|(f, m)| *f += *m * g);
        }
        // 4d. Stress-controlled walls: m_w ü = p·L + F·n − γ_w u̇ (u̇ at the half step).
        for k in 0..self.walls.len() {
            let a = match &self.walls[k].control {
                WallControl::Stress {
                    pressure,
                    mass,
                    damping,
                    length,
                } => {
                    let w = &self.walls[k];
                    let load = pressure * walls::wall_length(&self.walls, length);
                    let u = self.damping_velocity(k);
                    (load + w.force.dot(w.normal) - damping * u) / mass
                }
                _ => 0.0,
            };
            self.walls[k].acceleration = a;
        }
    }

    pub(super) fn account_work(&mut self, dt: f64) {
        let mut power = 0.0;
        for w in &self.walls {
            match &w.control {
                // The external load does work on the wall; the wall is part of the system.
                WallControl::Stress {
                    pressure, length, ..
                } => power += pressure * walls::wall_length(&self.walls, length) * w.velocity,
                // A driven wall does work on the particles: force on them · wall velocity.
                _ => power += -w.force.dot(w.normal) * w.velocity,
            }
        }
        self.work_in += power * dt;
    }

    pub(super) fn check_overlaps(&self, flagged: bool) -> Result<(), Diagnosis> {
        let limit = self.settings.max_overlap;
        let (ratio, pair) = if flagged {
            self.worst_pair_overlap()
        } else {
            (0.0, 0)
        };
        if ratio > limit {
            let [i, j] = self.pairs.pairs[pair];
            let p = &self.particles;
            let (a, b) = (i as usize, j as usize);
            let n = (p.pos[a] - p.pos[b]).normalize_or_zero();
            let approach_speed = -(p.vel[a] - p.vel[b]).dot(n);
            let m12 = p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]);
            let k_load = self.law.normal.loading_stiffness();
            return Err(self.diagnosis(Failure::PairOverlap {
                i: p.id_of(a),
                j: p.id_of(b),
                overlap: ratio * p.radius[a].min(p.radius[b]),
                ratio,
                approach_speed,
                impact_overlap: approach_speed.abs() * (m12 / k_load).sqrt(),
            }));
        }
        if ratio.is_nan() {
            let i = self.pairs.pairs[pair][0] as usize;
            return Err(self.diagnosis(Failure::NotFinite {
                particle: self.particles.id_of(i),
            }));
        }
        let p = &self.particles;
        for w in &self.walls {
            let (ratio, c) = w.worst_overlap;
            if ratio > limit || ratio.is_nan() {
                let a = p.radius[c as usize];
                let approach_speed = w.velocity - p.vel[c as usize].dot(w.normal);
                return Err(self.diagnosis(Failure::WallOverlap {
                    particle: p.id_of(c as usize),
                    wall: w.name.clone(),
                    overlap: ratio * a,
                    ratio,
                    approach_speed,
                    impact_overlap: approach_speed.abs()
                        * (p.mass[c as usize] / w.law.normal.loading_stiffness()).sqrt(),
                }));
            }
        }
        Ok(())
    }

    pub(super) fn diagnosis(&self, failure: Failure) -> Diagnosis {
        Diagnosis {
            step: self.step,
            time: self.time,
            failure,
            overlap_limit: self.settings.max_overlap,
            dt: self.settings.dt,
            suggested_dt: self.settings.suggested_dt.min(0.5 * self.settings.dt),
            recommended_dt: self.settings.suggested_dt,
        }
    }
}
