//! The simulation state and its time step.

use glam::DVec2;
use rayon::prelude::*;

use crate::contact::{self, ContactHistory, ContactLaw, NormalLaw, TangentialLaw};
use crate::diagnostics::{Diagnosis, Failure};
use crate::dispatch_law;
use crate::integrate;
use crate::neighbours::{self, PairList};
use crate::particles::Particles;
use crate::walls::{self, Wall, WallControl};

/// What one candidate pair did in the last step (zero when it does not touch).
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
    /// Candidate pairs with contact history.
    pub pairs: PairList,
    /// Per candidate pair: what it did in the last step.
    pub outcomes: Vec<PairOutcome>,
    /// Steps taken.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// Work done on the system by walls and external loads since the start, J.
    pub work_in: f64,
    /// Number of neighbour-list builds.
    pub neighbour_builds: u64,
    /// Per wall, the offset and time at which its current control took over (prescribed paths
    /// are relative to them).
    path_origins: Vec<(f64, f64)>,
    /// Positions at the last neighbour build.
    build_pos: Vec<DVec2>,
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
            outcomes: Vec::new(),
            step: 0,
            time: 0.0,
            work_in: 0.0,
            neighbour_builds: 0,
            path_origins,
            build_pos: Vec::new(),
            build_wall_offsets: vec![0.0; n_walls],
            initial_energy: None,
            energy_scale: 0.0,
            clock: (0, 0.0),
        };
        world.rebuild_neighbours();
        world.compute_forces();
        world
    }

    /// Advances the world by one time step Δt. The stages, in order:
    pub fn step(&mut self) -> Result<(), Diagnosis> {
        let dt = self.settings.dt;
        // 1. First half kick: v(t+Δt/2) = v(t) + F(t)/m·Δt/2 (particles and stress walls).
        integrate::half_kick(&mut self.particles, dt);
        self.kick_walls(dt);
        // 2. Drift: x(t+Δt) = x(t) + v(t+Δt/2)·Δt; driven walls follow their path.
        let max_move2 = integrate::drift(&mut self.particles, dt, &self.build_pos);
        self.move_walls(dt);
        self.time = self.time_at(self.step + 1);
        self.step += 1;
        // 3. Neighbour list: rebuilt only when something moved more than half the skin.
        if self.neighbours_stale(max_move2) {
            self.rebuild_neighbours();
        }
        // 4. Forces at x(t+Δt) with the half-step velocities: contacts, walls, gravity.
        let worst_pair = self.compute_forces();
        // 5. Second half kick: v(t+Δt) = v(t+Δt/2) + F(t+Δt)/m·Δt/2.
        integrate::half_kick(&mut self.particles, dt);
        self.kick_walls(dt);
        // 6. Bookkeeping and blow-up checks.
        self.account_work(dt);
        self.check_overlaps(worst_pair)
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

    /// Runs `steps` steps, stopping at the first failure.
    pub fn run(&mut self, steps: u64) -> Result<(), Diagnosis> {
        for _ in 0..steps {
            self.step()?;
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

    /// True when a particle moved more than half the skin since the last build (`max_move2`:
    /// the largest squared move, from the drift), or a wall and a particle together more than
    /// the skin.
    fn neighbours_stale(&self, max_move2: f64) -> bool {
        let half_skin = 0.5 * self.settings.skin;
        let wall_moved = self
            .walls
            .iter()
            .zip(&self.build_wall_offsets)
            .map(|(w, u)| (w.offset - u).abs())
            .fold(0.0, f64::max);
        let max_move = max_move2.sqrt();
        max_move > half_skin || max_move + wall_moved > self.settings.skin
    }

    /// Rebuilds the pair list and the wall candidate lists, keeping contact history.
    pub fn rebuild_neighbours(&mut self) {
        let p = &self.particles;
        let skin = self.settings.skin;
        let new_pairs = neighbours::candidate_pairs(&p.pos, &p.radius, skin);
        self.pairs.replace(new_pairs, p.len());
        self.outcomes = vec![PairOutcome::default(); self.pairs.len()];
        for w in &mut self.walls {
            let candidates: Vec<u32> = (0..p.len() as u32)
                .filter(|&i| w.distance(p.pos[i as usize]) < p.radius[i as usize] + skin)
                .collect();
            w.history = neighbours::carry_history(&w.candidates, &w.history, &candidates);
            w.candidates = candidates;
        }
        self.build_pos = self.particles.pos.clone();
        self.build_wall_offsets = self.walls.iter().map(|w| w.offset).collect();
        self.neighbour_builds += 1;
    }

    /// Stage 4: all forces. Returns the worst pair overlap `(δ/min a, pair index)`.
    fn compute_forces(&mut self) -> (f64, usize) {
        let dt = self.settings.dt;
        let law = self.law;
        // 4a. Pair contacts, in parallel; each pair writes only its own history and outcome.
        // 4b. Each particle's pair forces are summed in a fixed order (increasing pair index),
        //     so the result is bit-identical for any number of threads: on one thread while
        //     the pairs are computed, on several in one sequential pass afterwards.
        let frictional = law.friction.is_some();
        let one_thread = rayon::current_num_threads() == 1;
        let worst = {
            let p = &mut self.particles;
            let scatter = if one_thread {
                p.force.iter_mut().for_each(|f| *f = DVec2::ZERO);
                p.torque.iter_mut().for_each(|t| *t = 0.0);
                Some((&mut p.force[..], &mut p.torque[..], frictional))
            } else {
                None
            };
            let state = (&p.pos[..], &p.vel[..], &p.omega[..], &p.radius[..]);
            dispatch_law!(law, |n, t| pair_forces(
                n,
                t,
                state,
                &self.pairs.pairs,
                &mut self.pairs.history,
                &mut self.outcomes,
                dt,
                scatter
            ))
        };
        if !one_thread {
            scatter(
                &mut self.particles,
                &self.pairs.pairs,
                &self.outcomes,
                frictional,
            );
        }
        // 4c. Wall contacts, wall by wall, particle by particle (few: O(√N)).
        for w in &mut self.walls {
            let wall_law = w.law;
            dispatch_law!(wall_law, |n, t| wall_forces(
                n,
                t,
                &mut self.particles,
                w,
                dt
            ));
        }
        // 4d. Body force.
        let g = self.settings.gravity;
        if g != DVec2::ZERO {
            let p = &mut self.particles;
            p.force
                .par_iter_mut()
                .zip(p.mass.par_iter())
                .with_min_len(4096)
                .for_each(|(f, m)| *f += *m * g);
        }
        // 4e. Stress-controlled walls: m_w ü = p·L + F·n − γ_w u̇ (u̇ at the half step).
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
        worst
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

    fn check_overlaps(&self, (ratio, pair): (f64, usize)) -> Result<(), Diagnosis> {
        let limit = self.settings.max_overlap;
        if ratio > limit {
            let [i, j] = self.pairs.pairs[pair];
            let p = &self.particles;
            let (a, b) = (i as usize, j as usize);
            let n = (p.pos[a] - p.pos[b]).normalize_or_zero();
            let approach_speed = -(p.vel[a] - p.vel[b]).dot(n);
            let m12 = p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]);
            let k_load = self.law.normal.loading_stiffness();
            return Err(self.diagnosis(Failure::PairOverlap {
                i,
                j,
                overlap: self.outcomes[pair].overlap,
                ratio,
                approach_speed,
                impact_overlap: approach_speed.abs() * (m12 / k_load).sqrt(),
            }));
        }
        if ratio.is_nan() {
            return Err(self.diagnosis(Failure::NotFinite {
                particle: self.pairs.pairs[pair][0],
            }));
        }
        let p = &self.particles;
        for w in &self.walls {
            let (ratio, c) = w.worst_overlap;
            if ratio > limit || ratio.is_nan() {
                let a = p.radius[c as usize];
                let approach_speed = w.velocity - p.vel[c as usize].dot(w.normal);
                return Err(self.diagnosis(Failure::WallOverlap {
                    particle: c,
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
            return Err(self.diagnosis(Failure::NotFinite { particle: i as u32 }));
        }
        let e = self.energies();
        let total = e.total();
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
        for (k, o) in self.outcomes.iter().enumerate() {
            if o.overlap > 0.0 {
                let [i, j] = self.pairs.pairs[k];
                let a12 = contact::reduced_radius(p.radius[i as usize], p.radius[j as usize]);
                let h = &self.pairs.history[k];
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

    /// Number of touching pairs (δ > 0).
    pub fn contact_count(&self) -> usize {
        self.outcomes.iter().filter(|o| o.overlap > 0.0).count()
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

#[allow(clippy::too_many_arguments)]
/// Particle state read by the pair loop: positions, velocities, spins, radii.
type PairState<'a> = (&'a [DVec2], &'a [DVec2], &'a [f64], &'a [f64]);
/// Force and torque arrays to add each pair into as it is computed (one thread), and whether
/// torques are summed (frictional law).
type Scatter<'a> = Option<(&'a mut [DVec2], &'a mut [f64], bool)>;

#[allow(clippy::too_many_arguments)]
fn pair_forces<N: NormalLaw, T: TangentialLaw>(
    normal: &N,
    tangential: &T,
    (pos, vel, omega, radius): PairState<'_>,
    pairs: &[[u32; 2]],
    history: &mut [ContactHistory],
    outcomes: &mut [PairOutcome],
    dt: f64,
    scatter: Scatter<'_>,
) -> (f64, usize) {
    let contact =
        |(k, ((&[i, j], h), o)): (usize, ((&[u32; 2], &mut ContactHistory), &mut PairOutcome))| {
            let (i, j) = (i as usize, j as usize);
            let d = pos[i] - pos[j];
            let (ai, aj) = (radius[i], radius[j]);
            let reach = ai + aj;
            let dist2 = d.length_squared();
            if !(dist2 < reach * reach) {
                // Not touching (or NaN): the contact and its history end here.
                if dist2.is_nan() {
                    return (f64::NAN, k);
                }
                *h = ContactHistory::default();
                *o = PairOutcome::default();
                return (0.0, k);
            }
            let dist = dist2.sqrt();
            let n = if dist > 0.0 { d / dist } else { DVec2::X };
            let delta = reach - dist;
            // Lever arms to the middle of the overlap: one contact point for both bodies.
            let (li, lj) = (ai - 0.5 * delta, aj - 0.5 * delta);
            let c = contact::resolve(
                normal,
                tangential,
                delta,
                n,
                vel[i] - vel[j],
                omega[i],
                omega[j],
                li,
                lj,
                contact::reduced_radius(ai, aj),
                dt,
                h,
            );
            *o = PairOutcome {
                force: c.force,
                torque_i: c.torque_i,
                torque_j: c.torque_j,
                overlap: delta,
                normal: c.normal,
                sliding: c.sliding,
            };
            (delta / ai.min(aj), k)
        };
    // One thread: a plain loop (no scheduling cost); more: rayon. Each pair writes only its
    // own slots and the reduction picks the same maximum either way, so results are identical.
    if let Some((force, torque, frictional)) = scatter {
        // The same additions, in the same order, as `scatter` (zero outcomes included, so even
        // the signs of zeros agree).
        let mut worst = (0.0, 0);
        for (k, ((pair, h), o)) in pairs
            .iter()
            .zip(history.iter_mut())
            .zip(outcomes.iter_mut())
            .enumerate()
        {
            worst = worst_of(worst, contact((k, ((pair, &mut *h), &mut *o))));
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            force[i] += o.force;
            force[j] -= o.force;
            if frictional {
                torque[i] += o.torque_i;
                torque[j] += o.torque_j;
            }
        }
        worst
    } else {
        pairs
            .par_iter()
            .zip(history.par_iter_mut())
            .zip(outcomes.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .map(contact)
            .reduce(|| (0.0, 0), worst_of)
    }
}

/// The worse of two (overlap ratio, pair) candidates: NaN first, then the larger ratio, ties
/// to the lower index (deterministic whatever the order of reduction).
fn worst_of(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if a.0.is_nan() {
        a
    } else if b.0.is_nan() || b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// The pair forces added to the particles in pair order: the same additions, in the same order,
/// as the one-thread loop (a sequential pass: cheaper than a per-particle gather through the
/// CSR index, measured: `dem bench --n 1950,50000 --threads 2`).
fn scatter(p: &mut Particles, pairs: &[[u32; 2]], outcomes: &[PairOutcome], frictional: bool) {
    let (force, torque) = (&mut p.force, &mut p.torque);
    force.iter_mut().for_each(|f| *f = DVec2::ZERO);
    torque.iter_mut().for_each(|t| *t = 0.0);
    for (&[i, j], o) in pairs.iter().zip(outcomes) {
        let (i, j) = (i as usize, j as usize);
        force[i] += o.force;
        force[j] -= o.force;
        if frictional {
            torque[i] += o.torque_i;
            torque[j] += o.torque_j;
        }
    }
}

fn wall_forces<N: NormalLaw, T: TangentialLaw>(
    normal: &N,
    tangential: &T,
    p: &mut Particles,
    w: &mut Wall,
    dt: f64,
) {
    let n = w.normal;
    let v_wall = w.velocity * n;
    let plane = w.origin.dot(n) + w.offset;
    let mut total = DVec2::ZERO;
    let mut virial = [0.0; 3];
    let mut worst = (0.0, 0);
    for (&c, h) in w.candidates.iter().zip(w.history.iter_mut()) {
        let ci = c;
        let c = c as usize;
        let a = p.radius[c];
        let dist = p.pos[c].dot(n) - plane;
        let delta = a - dist;
        if !(delta > 0.0) {
            if delta.is_nan() {
                worst = (f64::NAN, ci);
            }
            *h = ContactHistory::default();
            continue;
        }
        if delta / a > worst.0 {
            worst = (delta / a, ci);
        }
        // The wall as a body of infinite mass and radius: a12 = 2a, contact point on the wall.
        let out = contact::resolve(
            normal,
            tangential,
            delta,
            n,
            p.vel[c] - v_wall,
            p.omega[c],
            0.0,
            dist,
            0.0,
            2.0 * a,
            dt,
            h,
        );
        p.force[c] += out.force;
        p.torque[c] += out.torque_i;
        total -= out.force;
        let l = dist * n; // r_p − c
        virial[0] += l.x * out.force.x;
        virial[1] += l.y * out.force.y;
        virial[2] += 0.5 * (l.x * out.force.y + l.y * out.force.x);
    }
    w.force = total;
    w.virial = virial;
    w.worst_overlap = worst;
}
