//! The simulation state and its time step.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec2;
use rayon::prelude::*;

use crate::model::contact::{self, ContactLaw};
use crate::engine::diagnostics::{Diagnosis, Failure};
use crate::dispatch_law;
use crate::engine::blocks::{self, PairState};
use crate::engine::fast::{Kernels, Workspace};
use crate::engine::forces;
use crate::engine::integrate;
use crate::engine::neighbours::{self, PairList};
use crate::model::particles::Particles;
use crate::engine::wall_contacts::{self, WallSide, WallSum};
use crate::model::walls::{self, Wall, WallControl};

/// What one candidate pair did in the last step (zero when it does not touch), as
/// [`World::outcomes`] reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairOutcome {
    /// Force on i (on j it is the negative), N.
    pub force: DVec2,
    /// Torque on i, N m.
    pub torque_i: f64,
    /// Torque on j, N m.
    pub torque_j: f64,
    /// Overlap δ, m (0 when not touching).
    pub overlap: f64,
    /// Normal force f^n, N.
    pub normal: f64,
    /// True when the contact slid.
    pub sliding: bool,
}

/// Settings of a world that are not state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// Time step Δt, s.
    pub dt: f64,
    /// Gravity g, m/s² (default zero).
    pub gravity: DVec2,
    /// Verlet skin, m: pairs closer than a_i + a_j + skin are candidates. Default 0.1·a_min…
    /// chosen by the scenario loader.
    pub skin: f64,
    /// A run stops when an overlap exceeds this fraction of the smaller radius (default 0.2).
    pub max_overlap: f64,
    /// A time step to suggest when the run blows up, s.
    pub suggested_dt: f64,
}

/// Energy terms of the system, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// Σ ½ m v².
    pub kinetic: f64,
    /// Σ ½ I ω².
    pub rotational: f64,
    /// Elastic energy in contact springs (normal and tangential), pairs and walls.
    pub elastic: f64,
    /// Gravitational potential −Σ m g·r.
    pub gravitational: f64,
    /// Kinetic energy of stress-controlled walls.
    pub walls: f64,
}

impl Energies {
    /// Total mechanical energy.
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.elastic + self.gravitational + self.walls
    }
}

/// A 2D DEM world: particles, walls, contact law, neighbour list, clock.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct World {
    /// Particles.
    pub particles: Particles,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Particle–particle contact law.
    pub law: ContactLaw,
    /// Settings.
    pub settings: Settings,
    /// Candidate pairs with contact history and last forces.
    pub pairs: PairList,
    /// Steps taken.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// Work done on the system by walls and external loads since the start, J.
    pub work_in: f64,
    /// Number of neighbour-list builds.
    pub neighbour_builds: u64,
    /// Wall-clock time spent in neighbour-list builds (reorders included), s: a diagnostic for
    /// `dem bench`, never part of the state (not saved, not compared).
    #[serde(skip)]
    pub neighbour_build_seconds: f64,
    /// Steps whose kick, drift and pair forces ran as one sweep ([`crate::engine::fast::sweep`]).
    #[serde(default)]
    pub swept_steps: u64,
    /// Per wall, the offset and time at which its current control took over (prescribed paths
    /// are relative to them).
    path_origins: Vec<(f64, f64)>,
    /// Positions at the last neighbour build.
    build_pos: Vec<DVec2>,
    /// An upper bound on how far any particle has moved since the last build, m: the exact
    /// distance at the last check plus Σ max|v|·Δt since (∞: check at the next step).
    #[serde(skip, default = "infinite")]
    move_bound: f64,
    /// Wall offsets at the last neighbour build.
    build_wall_offsets: Vec<f64>,
    /// Mechanical energy and work put in when the energy-growth check started (its first
    /// call, e.g. the start of a loading after a preparation).
    initial_energy: Option<(f64, f64)>,
    /// Largest energy scale seen, for the energy-growth check.
    energy_scale: f64,
    /// The step and time from which the clock counts with the current Δt:
    /// time = t0 + (step − step0)·Δt (exact multiples, no accumulated rounding).
    #[serde(default)]
    clock: (u64, f64),
    /// Torques may hold values of an earlier frictional step (cleared before a frictionless
    /// step, which leaves them alone).
    #[serde(skip, default = "yes")]
    torque_stale: bool,
    /// The kernels this world runs (the machine code of its pair loop and kicks; never a result).
    #[serde(skip)]
    pub kernels: Kernels,
    /// Working memory of the kernels.
    #[serde(skip)]
    workspace: Workspace,
    /// The smallest radius, m (0: not yet known; found at the next force evaluation).
    #[serde(skip)]
    min_radius: f64,
    /// Bounds from the last step inside a [`World::run`], for deciding whether the next may
    /// sweep ([`World::sweep_keeps_list`]): the largest |v|² after its drift, m²/s², an upper
    /// bound on max |F|/m of its forces, m/s², and the largest 1/m, 1/kg (NaN: unknown, do not
    /// sweep).
    #[serde(skip, default = "unknown_bounds")]
    last_bounds: (f64, f64, f64),
    /// Spatial reordering: the fraction of cross-block pairs right after the last reorder
    /// (`None` before the first) and at the last neighbour build.
    #[serde(default)]
    locality: Locality,
}

/// When to reorder the particles along space (worlds of more than one block of the pair loop).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Locality {
    /// Cross-block pair fraction right after the last reorder; `None` before the first.
    pub after_reorder: Option<f64>,
    /// Cross-block pair fraction at the last neighbour build.
    pub now: f64,
    /// Reorders so far.
    pub reorders: u64,
}

impl Locality {
    /// Reorder when there has been none yet, or when mixing has raised the fraction of cross
    /// pairs well above what the last reorder achieved (1.5× plus one point: the sort costs
    /// about one neighbour build, so it should buy a lasting gain).
    fn due(&self) -> bool {
        match self.after_reorder {
            None => true,
            Some(f0) => self.now > 1.5 * f0 + 0.01,
        }
    }
}

fn yes() -> bool {
    true
}

fn infinite() -> f64 {
    f64::INFINITY
}

fn unknown_bounds() -> (f64, f64, f64) {
    (f64::NAN, f64::NAN, f64::NAN)
}

impl World {
    /// A world at t = 0; forces are evaluated at once so the first half kick has them.
    pub fn new(
        particles: Particles,
        walls: Vec<Wall>,
        law: ContactLaw,
        settings: Settings,
    ) -> Self {
        let n_walls = walls.len();
        let path_origins = walls.iter().map(|w| (w.offset, 0.0)).collect();
        let mut world = Self {
            particles,
            walls,
            law,
            settings,
            pairs: PairList::default(),
            step: 0,
            time: 0.0,
            work_in: 0.0,
            neighbour_builds: 0,
            neighbour_build_seconds: 0.0,
            swept_steps: 0,
            path_origins,
            build_pos: Vec::new(),
            move_bound: f64::INFINITY,
            build_wall_offsets: vec![0.0; n_walls],
            initial_energy: None,
            energy_scale: 0.0,
            clock: (0, 0.0),
            torque_stale: true,
            kernels: Kernels::default(),
            workspace: Workspace::default(),
            min_radius: 0.0,
            locality: Locality::default(),
            last_bounds: unknown_bounds(),
        };
        world.rebuild_neighbours();
        world.clear_forces();
        world.compute_forces(true);
        world
    }

    /// Zero forces and torques (stage 4 adds into them).
    fn clear_forces(&mut self) {
        let p = &mut self.particles;
        p.force.iter_mut().for_each(|f| *f = DVec2::ZERO);
        p.torque.iter_mut().for_each(|t| *t = 0.0);
        self.torque_stale = false;
    }

    /// True when some contact law has friction: only then are there torques and spins change.
    pub fn rotating(&self) -> bool {
        self.law.friction.is_some() || self.walls.iter().any(|w| w.law.friction.is_some())
    }

    /// Advances the world by one time step Δt.
    pub fn step(&mut self) -> Result<(), Diagnosis> {
        self.advance(false, false)
    }

    /// One step. The stages, in order (`kick_pending`: the second half kick of the previous
    /// step is still to be applied, and is, in the first pass; `defer_kick`: leave this step's
    /// second half kick of the particles to the next one; see [`World::run`]):
    fn advance(&mut self, kick_pending: bool, defer_kick: bool) -> Result<(), Diagnosis> {
        let dt = self.settings.dt;
        let rotation = self.rotating();
        if !rotation && self.torque_stale {
            self.particles.torque.iter_mut().for_each(|t| *t = 0.0);
            self.torque_stale = false;
        }
        // 1–2 for the walls: stress walls kick, driven walls follow their path.
        self.kick_walls(dt);
        self.move_walls(dt);
        self.time = self.time_at(self.step + 1);
        self.step += 1;
        let kicks = if kick_pending { 2 } else { 1 };
        let sweeps = self.sweeps();
        let flagged = if sweeps && kick_pending && self.sweep_keeps_list(dt) {
            // 1, 2, 4a and 4b in one sweep, block by block (`block_pass`): when the drift cannot
            // make the neighbour list stale, stage 3 has nothing to do before the forces.
            let out = self.sweep(dt, rotation, kicks, !defer_kick);
            self.swept_steps += 1;
            self.move_bound += out.max_speed2.sqrt() * dt;
            let stale = self.neighbours_stale();
            debug_assert!(!stale, "the sweep's bound ruled a rebuild out");
            self.body_forces_and_wall_accelerations();
            // |F|/m ≤ max|F|·max(1/m) with gravity added after the forces were taken (the
            // sweep's largest |F| includes the walls' contacts, added before the pairs).
            let max_inv_mass = self.last_bounds.2;
            let g = self.settings.gravity.length();
            let accel = out.max_force2.sqrt() * max_inv_mass + g;
            self.last_bounds = (out.max_speed2, accel, max_inv_mass);
            if stale {
                self.rebuild_neighbours();
            }
            out.flagged
        } else {
            // 1. First half kick v(t+Δt/2) = v(t) + F(t)/m·Δt/2, and
            // 2. drift x(t+Δt) = x(t) + v(t+Δt/2)·Δt, in one pass (which clears F for stage 4).
            let max_speed2 = self.kernels.kick_drift(&mut self.particles, dt, rotation, kicks);
            self.move_bound += max_speed2.sqrt() * dt;
            // 3. Neighbour list: rebuilt only when something moved more than half the skin.
            if self.neighbours_stale() {
                self.rebuild_neighbours();
            }
            // 4. Forces at x(t+Δt) with the half-step velocities: walls and pairs (the walls
            //    after the pairs in a world of one block), gravity.
            let flagged = self.compute_forces(!defer_kick);
            // The bounds only a next step of this run that may sweep reads.
            self.last_bounds = if defer_kick && sweeps {
                let p = &self.particles;
                let (accel2, max_inv_mass) =
                    integrate::max_accel2_and_inv_mass(&p.force, &p.inv_mass);
                (max_speed2, accel2.sqrt(), max_inv_mass)
            } else {
                unknown_bounds()
            };
            flagged
        };
        self.torque_stale |= rotation;
        // 5. Second half kick: v(t+Δt) = v(t+Δt/2) + F(t+Δt)/m·Δt/2.
        if !defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        self.kick_walls(dt);
        // 6. Bookkeeping and blow-up checks (a run that stops has full-step velocities).
        self.account_work(dt);
        let checked = self.check_overlaps(flagged);
        if checked.is_err() && defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        checked
    }

    /// True when this world's steps may sweep: over several blocks, where the sweep pays (one
    /// pass of memory traffic less, and on several threads one barrier less: −5 to −15 % at
    /// 5·10⁴–10⁶ disks on two threads; on one thread, since each block's touching pairs come
    /// first, −5 % at 5·10⁴–10⁶ with the two builds side by side and −7 to −16 % at 10⁵ alone).
    /// One block is in the cache anyway.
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
    fn time_at(&self, step: u64) -> f64 {
        self.clock.1 + (step - self.clock.0) as f64 * self.settings.dt
    }

    /// Changes the time step from the next step on (the clock and the walls' paths continue
    /// from here). Check it against the stability bound first (`Scenario` does for its own).
    pub fn set_dt(&mut self, dt: f64) {
        self.clock = (self.step, self.time);
        self.settings.dt = dt;
    }

    /// Runs `steps` steps, stopping at the first failure. Bit-identical to calling
    /// [`World::step`] `steps` times; inside the run the second half kick of each step and the
    /// first of the next are applied in one pass over the particles (the same two additions,
    /// one pass of memory traffic less), and — on several threads, over several blocks — on
    /// the steps that cannot need a neighbour rebuild the kicks, the drift and the pair forces
    /// run as one sweep, block by block ([`crate::engine::fast::sweep`]; counted in
    /// [`World::swept_steps`]).
    pub fn run(&mut self, steps: u64) -> Result<(), Diagnosis> {
        self.run_until(steps, &crate::engine::diagnostics::NEVER).map(|_| ())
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

    /// Checks what a world read from a file must hold before it can step: every per-particle
    /// array of one length, ids a permutation, radii and masses positive, pair indices in range
    /// and grouped by block, per-pair and per-wall arrays of their lists' lengths, walls named by
    /// index that exist, settings in range. The error names the field (a crafted or damaged
    /// restart file had panicked by indexing past an array's end).
    pub fn check_consistent(&self) -> Result<(), String> {
        let p = &self.particles;
        let n = p.len();
        let lens = [
            ("particles.id", p.id.len()),
            ("particles.vel", p.vel.len()),
            ("particles.angle", p.angle.len()),
            ("particles.omega", p.omega.len()),
            ("particles.radius", p.radius.len()),
            ("particles.mass", p.mass.len()),
            ("particles.inv_mass", p.inv_mass.len()),
            ("particles.inv_inertia", p.inv_inertia.len()),
            ("particles.force", p.force.len()),
            ("particles.torque", p.torque.len()),
            ("build_pos", self.build_pos.len()),
        ];
        if n == 0 {
            return Err("particles.pos: no particles".into());
        }
        if let Some((field, len)) = lens.iter().find(|(_, len)| *len != n) {
            return Err(format!(
                "{field}: {len} entries for {n} particles (particles.pos)"
            ));
        }
        let mut seen = vec![false; n];
        for &id in &p.id {
            match seen.get_mut(id as usize) {
                Some(s) if !*s => *s = true,
                _ => return Err(format!("particles.id: {id} is repeated or not below {n}")),
            }
        }
        for i in 0..n {
            let positive = |v: f64| v > 0.0 && v.is_finite();
            if !(positive(p.radius[i]) && positive(p.mass[i])) {
                return Err(format!(
                    "particles.radius/mass of particle {}: not positive",
                    p.id[i]
                ));
            }
            if !(positive(p.inv_mass[i]) && positive(p.inv_inertia[i])) {
                return Err(format!(
                    "particles.inv_mass/inv_inertia of particle {}: not positive",
                    p.id[i]
                ));
            }
        }
        let pairs = &self.pairs;
        let mut block = 0;
        for (k, &[i, j]) in pairs.pairs.iter().enumerate() {
            if i == j || i as usize >= n || j as usize >= n {
                return Err(format!("pairs.pairs[{k}] = [{i}, {j}]: an index beyond the {n} particles, or a particle paired with itself"));
            }
            let b = i as usize / blocks::BLOCK;
            if b < block {
                return Err(format!("pairs.pairs[{k}]: the pairs are not grouped by the block of their first particle"));
            }
            block = b;
        }
        // (Restart files written before the pair forces were kept have none: zero.)
        let forces = match pairs.force.len() {
            0 => pairs.pairs.len(),
            len => len,
        };
        for (field, len) in [
            ("pairs.history", pairs.history.len()),
            ("pairs.force", forces),
        ] {
            if len != pairs.pairs.len() {
                return Err(format!(
                    "{field}: {len} entries for {} pairs",
                    pairs.pairs.len()
                ));
            }
        }
        let nw = self.walls.len();
        for (field, len) in [
            ("path_origins", self.path_origins.len()),
            ("build_wall_offsets", self.build_wall_offsets.len()),
        ] {
            if len != nw {
                return Err(format!("{field}: {len} entries for {nw} walls"));
            }
        }
        for (k, w) in self.walls.iter().enumerate() {
            if !(w.normal.is_finite() && (w.normal.length() - 1.0).abs() < 1e-9) {
                return Err(format!("walls[{k}].normal: not a unit vector"));
            }
            if let WallControl::Stress {
                length: walls::WallLength::Between(a, b),
                mass,
                ..
            } = w.control
            {
                if a >= nw || b >= nw || a == k || b == k {
                    return Err(format!(
                        "walls[{k}].control: the length between walls {a} and {b}, of {nw}"
                    ));
                }
                if !(mass > 0.0) {
                    return Err(format!(
                        "walls[{k}].control: a stress-controlled wall of mass {mass}"
                    ));
                }
            }
            if w.history.len() != w.candidates.len() {
                return Err(format!(
                    "walls[{k}].history: {} entries for {} candidates",
                    w.history.len(),
                    w.candidates.len()
                ));
            }
            if let Some(&c) = w.candidates.iter().find(|&&c| c as usize >= n) {
                return Err(format!("walls[{k}].candidates: particle {c} of {n}"));
            }
        }
        let s = &self.settings;
        if !(s.dt > 0.0 && s.skin > 0.0 && s.max_overlap > 0.0 && s.max_overlap <= 1.0) {
            return Err("settings: dt and skin must be positive, max_overlap in (0, 1]".into());
        }
        if self.clock.0 > self.step {
            return Err(format!(
                "clock: starts at step {} after the current step {}",
                self.clock.0, self.step
            ));
        }
        Ok(())
    }

    /// Gives wall `k` a new control from now on, starting from where the wall is (a change at a
    /// step boundary; a stress-controlled wall keeps its velocity, a prescribed one follows its
    /// path from the current offset and time).
    pub fn set_wall_control(&mut self, k: usize, control: WallControl) {
        let w = &mut self.walls[k];
        w.control = control;
        if !w.is_stress_controlled() {
            w.acceleration = 0.0;
        }
        self.path_origins[k] = (w.offset, self.time);
    }

    /// Changes the period of wall `k`'s cosine path from now on without a jump: the wall keeps
    /// its position and the phase of its path (the fraction of the travel done), and moves on at
    /// the new rate (its speed scales by T_old/T_new). Returns false if the wall is not on a
    /// cosine path or `period` is not positive.
    pub fn retime_cosine(&mut self, k: usize, period: f64) -> bool {
        let w = &mut self.walls[k];
        let WallControl::Cosine {
            travel,
            period: old,
            start,
        } = w.control
        else {
            return false;
        };
        if !(period > 0.0 && period.is_finite()) {
            return false;
        }
        let t = self.time;
        let theta =
            (2.0 * std::f64::consts::PI * (t - start) / old).clamp(0.0, std::f64::consts::PI);
        let start_new = t - theta * period / (2.0 * std::f64::consts::PI);
        // u(t) = u0 + travel (1 − cos θ)/2 must still give the wall's offset now.
        let u0 = w.offset - travel * 0.5 * (1.0 - theta.cos());
        w.control = WallControl::Cosine {
            travel,
            period,
            start: start_new,
        };
        self.path_origins[k] = (u0, self.path_origins[k].1);
        true
    }

    fn kick_walls(&mut self, dt: f64) {
        for w in &mut self.walls {
            if w.is_stress_controlled() {
                w.velocity += w.acceleration * 0.5 * dt;
            }
        }
    }

    fn move_walls(&mut self, dt: f64) {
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

    /// True when a particle moved more than half the skin since the last build, or a wall and a
    /// particle together more than the skin. The distances from the positions at the build are
    /// measured only when the running bound (Σ max|v|·Δt since the last measurement) says the
    /// limit may have been reached; the bound is never below the true distance, so the list is
    /// rebuilt at exactly the steps a measurement at every step would choose, without reading
    /// the build positions on the other steps.
    fn neighbours_stale(&mut self) -> bool {
        // The margin covers the rounding of the running sum.
        if !self.beyond_skin(self.move_bound * (1.0 + 1e-9)) {
            return false;
        }
        let exact = integrate::max_displacement2(&self.particles.pos, &self.build_pos).sqrt();
        self.move_bound = exact;
        self.beyond_skin(exact)
    }

    /// True when particles that moved up to `d` since the last build could have come within
    /// reach of a pair or wall the list lacks: d beyond half the skin, or d plus the walls'
    /// travel beyond the skin.
    fn beyond_skin(&self, d: f64) -> bool {
        let (skin, half_skin) = (self.settings.skin, 0.5 * self.settings.skin);
        let wall_moved = self
            .walls
            .iter()
            .zip(&self.build_wall_offsets)
            .map(|(w, u)| (w.offset - u).abs())
            .fold(0.0, f64::max);
        d > half_skin || d + wall_moved > skin
    }

    /// Rebuilds the pair list and the wall candidate lists, keeping contact history. A world of
    /// more than one block is first reordered along space when its locality has decayed
    /// ([`Locality`]).
    pub fn rebuild_neighbours(&mut self) {
        let start = std::time::Instant::now();
        let reorder = self.particles.len() > blocks::BLOCK && self.locality.due();
        if reorder {
            self.reorder_along_space();
        }
        let p = &self.particles;
        let skin = self.settings.skin;
        let new_pairs = neighbours::candidate_pairs(&p.pos, &p.radius, skin);
        self.pairs.replace(new_pairs, &p.pos, &p.radius);
        for w in &mut self.walls {
            let candidates: Vec<u32> = (0..p.len() as u32)
                .filter(|&i| w.distance(p.pos[i as usize]) < p.radius[i as usize] + skin)
                .collect();
            w.history = neighbours::carry_history(&w.candidates, &w.history, &candidates);
            w.candidates = candidates;
        }
        self.build_pos = self.particles.pos.clone();
        self.move_bound = 0.0;
        self.min_radius = 0.0;
        self.build_wall_offsets = self.walls.iter().map(|w| w.offset).collect();
        self.neighbour_builds += 1;
        if p.len() > blocks::BLOCK {
            self.locality.now = self.pairs.cross_block_fraction();
            if reorder {
                self.locality.after_reorder = Some(self.locality.now);
                self.locality.reorders += 1;
            }
        }
        self.neighbour_build_seconds += start.elapsed().as_secs_f64();
    }

    /// Reorders the particles along a Morton curve of cells ([`neighbours::spatial_order`]),
    /// renumbering the pair list and the wall candidates with their history and last forces. A
    /// pair whose ends swap order stores the force on its new first particle (the negative);
    /// its tangential spring ξ stays as it is: ξ and the slip are measured along t = ẑ × n, and
    /// swapping the ends flips both the slip and n, so ξ along t is the same number. The world is consistent afterwards (the next
    /// step rebuilds the neighbour list); `rebuild_neighbours` calls it when locality decays.
    pub fn reorder_along_space(&mut self) {
        let p = &self.particles;
        let a_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let order = neighbours::spatial_order(&p.pos, 2.0 * a_max + self.settings.skin);
        self.renumber(&order);
    }

    /// Moves the particle at index `order[k]` to index k (`order` a permutation of 0..n),
    /// renumbering pairs and wall candidates with their history and last forces.
    pub fn renumber(&mut self, order: &[u32]) {
        let mut new_index = vec![0u32; order.len()];
        for (k, &old) in order.iter().enumerate() {
            new_index[old as usize] = k as u32;
        }
        self.particles.permute(order);
        let pl = &mut self.pairs;
        let mut moved: Vec<([u32; 2], contact::PackedHistory, DVec2)> = pl
            .pairs
            .iter()
            .zip(&pl.history)
            .zip(&pl.force)
            .map(|((&[i, j], &h), &f)| {
                let (a, b) = (new_index[i as usize], new_index[j as usize]);
                if a < b {
                    ([a, b], h, f)
                } else {
                    ([b, a], h, -f)
                }
            })
            .collect();
        moved.sort_unstable_by_key(|m| m.0);
        pl.pairs = moved.iter().map(|m| m.0).collect();
        pl.history = moved.iter().map(|m| m.1).collect();
        pl.force = moved.iter().map(|m| m.2).collect();
        pl.repair(order.len());
        for w in &mut self.walls {
            let mut c: Vec<(u32, contact::ContactHistory)> = w
                .candidates
                .iter()
                .map(|&c| new_index[c as usize])
                .zip(w.history.iter().copied())
                .collect();
            c.sort_unstable_by_key(|c| c.0);
            w.candidates = c.iter().map(|c| c.0).collect();
            w.history = c.iter().map(|c| c.1).collect();
        }
        // Positions at the last build move with their particles (the rebuild resets them).
        self.build_pos.clear();
        self.move_bound = f64::INFINITY;
    }

    /// The state of the spatial reordering (for benchmarks and tests).
    pub fn locality(&self) -> Locality {
        self.locality
    }

    /// Stage 4: all forces, added into the (cleared) force and torque arrays (the walls'
    /// contacts, the pairs, gravity: the sweep's order; in a world of one block the walls after
    /// the pairs); the pair forces
    /// are kept for [`World::outcomes`] when `keep_pair_forces`. Returns true when the pair
    /// loop saw an overlap beyond the limit or a position that is not finite.
    fn compute_forces(&mut self, keep_pair_forces: bool) -> bool {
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
    fn overlap_limits(&mut self) -> (f64, f64) {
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
    fn body_forces_and_wall_accelerations(&mut self) {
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
                    (load + w.force.dot(w.normal) - damping * w.velocity) / mass
                }
                _ => 0.0,
            };
            self.walls[k].acceleration = a;
        }
    }

    /// What every candidate pair did in the last force evaluation, from the stored pair forces,
    /// the contact histories and the positions (which have not moved since): overlap, force,
    /// normal force f^n = f·n, torques −l f_t with f_t = f·t. O(pairs), for outputs. The pair
    /// forces are stored on the last step of each [`World::run`] (and by every [`World::step`]);
    /// when a run stops on a failure mid-way they are those of the last completed run, while
    /// overlaps and the diagnosis are of the failing step.
    pub fn outcomes(&self) -> Vec<PairOutcome> {
        let p = &self.particles;
        let frictional = self.law.friction.is_some();
        let pl = &self.pairs;
        pl.pairs
            .iter()
            .zip(&pl.force)
            .zip(&pl.history)
            .map(|((&[i, j], &force), h)| {
                let (i, j) = (i as usize, j as usize);
                let Some((delta, n)) = touch(p, i, j) else {
                    return PairOutcome::default();
                };
                let ft = if frictional { force.dot(n.perp()) } else { 0.0 };
                PairOutcome {
                    force,
                    torque_i: -(p.radius[i] - 0.5 * delta) * ft,
                    torque_j: -(p.radius[j] - 0.5 * delta) * ft,
                    overlap: delta,
                    normal: force.dot(n),
                    sliding: frictional && h.unpack().tangential.sliding,
                }
            })
            .collect()
    }

    fn account_work(&mut self, dt: f64) {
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

    fn check_overlaps(&self, flagged: bool) -> Result<(), Diagnosis> {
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

    fn diagnosis(&self, failure: Failure) -> Diagnosis {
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

    /// Checks that every particle's state is finite and that the mechanical energy has not
    /// grown by more than `tolerance` (fraction of the energy scale) beyond the work put in.
    /// Meant for output intervals (it is O(N + contacts)).
    pub fn check_health(&mut self, tolerance: f64) -> Result<Energies, Diagnosis> {
        let p = &self.particles;
        if let Some(i) = (0..p.len())
            .find(|&i| !(p.pos[i].is_finite() && p.vel[i].is_finite() && p.omega[i].is_finite()))
        {
            return Err(self.diagnosis(Failure::NotFinite {
                particle: p.id_of(i),
            }));
        }
        let e = self.energies();
        let total = e.total();
        if !total.is_finite() {
            let speed = |i: usize| p.vel[i].x.hypot(p.vel[i].y); // no overflow of v²
            let fastest = (0..p.len())
                .max_by(|&a, &b| speed(a).total_cmp(&speed(b)))
                .unwrap_or(0);
            return Err(self.diagnosis(Failure::EnergyNotFinite {
                particle: p.id_of(fastest),
                speed: if p.is_empty() { 0.0 } else { speed(fastest) },
            }));
        }
        let (e0, w0) = *self.initial_energy.get_or_insert((total, self.work_in));
        let work = self.work_in - w0;
        let positive = e.kinetic + e.rotational + e.elastic + e.walls;
        self.energy_scale = self
            .energy_scale
            .max(positive)
            .max(work.abs())
            .max((e.gravitational).abs());
        let excess = total - e0 - work;
        if excess > tolerance * self.energy_scale && excess > 0.0 {
            return Err(self.diagnosis(Failure::EnergyGrowth {
                excess,
                scale: self.energy_scale,
            }));
        }
        Ok(e)
    }

    /// Energy terms, summed in a fixed order.
    pub fn energies(&self) -> Energies {
        let p = &self.particles;
        let mut elastic = 0.0;
        let kt = self.law.friction.map_or(0.0, |f| f.kt);
        for (k, o) in self.outcomes().iter().enumerate() {
            if o.overlap > 0.0 {
                let [i, j] = self.pairs.pairs[k];
                let a12 = contact::reduced_radius(p.radius[i as usize], p.radius[j as usize]);
                let h = self.pairs.history[k].unpack();
                elastic += self.law.normal.elastic_energy(o.overlap, h.delta_max, a12)
                    + 0.5 * kt * h.tangential.xi * h.tangential.xi;
            }
        }
        for w in &self.walls {
            let kt = w.law.friction.map_or(0.0, |f| f.kt);
            for (&c, h) in w.candidates.iter().zip(&w.history) {
                let a = p.radius[c as usize];
                let delta = a - w.distance(p.pos[c as usize]);
                if delta > 0.0 {
                    elastic += w.law.normal.elastic_energy(delta, h.delta_max, 2.0 * a)
                        + 0.5 * kt * h.tangential.xi * h.tangential.xi;
                }
            }
        }
        let g = self.settings.gravity;
        let gravitational = -p
            .pos
            .iter()
            .zip(&p.mass)
            .map(|(r, m)| m * g.dot(*r))
            .sum::<f64>();
        let walls = self
            .walls
            .iter()
            .map(|w| 0.5 * w.mass() * w.velocity * w.velocity)
            .sum();
        Energies {
            kinetic: p.kinetic_energy(),
            rotational: p.rotational_energy(),
            elastic,
            gravitational,
            walls,
        }
    }

    /// The deepest pair overlap `(δ/min(a_i, a_j), pair)` (NaN first; 0 without contacts).
    pub fn worst_pair_overlap(&self) -> (f64, usize) {
        let p = &self.particles;
        forces::worst_pair_overlap(&p.pos, &p.radius, &self.pairs.pairs)
    }

    /// Number of touching pairs (δ > 0).
    pub fn contact_count(&self) -> usize {
        let p = &self.particles;
        self.pairs
            .pairs
            .iter()
            .filter(|&&[i, j]| touch(p, i as usize, j as usize).is_some())
            .count()
    }

    /// Number of touching particle–wall contacts.
    pub fn wall_contact_count(&self) -> usize {
        let p = &self.particles;
        self.walls
            .iter()
            .map(|w| {
                w.candidates
                    .iter()
                    .filter(|&&c| w.distance(p.pos[c as usize]) < p.radius[c as usize])
                    .count()
            })
            .sum()
    }
}

/// Overlap δ and normal n (from j to i) of pair (i, j) when it touches: the same arithmetic as
/// the pair loop, so both agree on which pairs touch (NaN: not touching).
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn touch(p: &Particles, i: usize, j: usize) -> Option<(f64, DVec2)> {
    let d = p.pos[i] - p.pos[j];
    let reach = p.radius[i] + p.radius[j];
    let dist2 = d.length_squared();
    if !(dist2 < reach * reach) {
        return None;
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist.max(f64::MIN_POSITIVE));
    Some((reach - dist, n))
}
