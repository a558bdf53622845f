//! The simulation state: particles, walls, the contact law, the neighbour list with the contact
//! history, the clock; its settings, the kernels it runs and their working memory apart
//! ([`World`]'s fields say which is which). The time step is [`step`], the state's health and the
//! energies [`health`].

mod predicted;
mod step;

pub mod health;

use crate::model::timestep::Integrator;
use glam::DVec2;

use crate::engine::blocks;
use crate::engine::fast::{Kernels, Workspace};
use crate::engine::integrate;
use crate::engine::neighbours::{self, PairList};
use crate::model::contact::{self, ContactLaw};
use crate::model::particles::Particles;
use crate::model::walls::{Wall, WallControl};

pub use health::{Energies, PairOutcome};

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
    /// The time integration scheme (velocity Verlet unless a scenario asks for another; files
    /// written before the choice existed read as velocity Verlet, which they ran; it is written
    /// only when it is another, so velocity Verlet's files and cache keys are as they were).
    #[serde(default, skip_serializing_if = "Integrator::is_default")]
    pub integrator: Integrator,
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
    /// Working memory of the predicted scheme (empty under velocity Verlet).
    #[serde(skip)]
    scheme: crate::engine::predicted::Work,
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
            scheme: Default::default(),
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

    /// Changes the time step from the next step on (the clock and the walls' paths continue
    /// from here). Check it against the stability bound first (`Scenario` does for its own).
    pub fn set_dt(&mut self, dt: f64) {
        self.clock = (self.step, self.time);
        self.settings.dt = dt;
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

    /// Changes the particles' contact law from the next step on (the walls keep theirs). The
    /// world keeps what the law implies: a law without friction drops the tangential spring of
    /// every contact, pairs and walls (a frictionless scene does no tangential work and keeps no
    /// tangential history), and the energy-growth check starts anew from this state (the new
    /// law's elastic energy is another function of the same overlaps).
    pub fn set_law(&mut self, law: ContactLaw) {
        if law.friction.is_none() && self.law.friction.is_some() {
            for h in &mut self.pairs.history {
                let mut plain = h.unpack();
                plain.tangential = Default::default();
                *h = contact::PackedHistory::pack(plain);
            }
            for wall in &mut self.walls {
                for h in &mut wall.history {
                    h.tangential = Default::default();
                }
            }
        }
        self.law = law;
        self.initial_energy = None;
        self.energy_scale = 0.0;
    }

    /// Sets the pressure of stress-controlled wall `k`, N/m (false when it is not one).
    pub fn set_wall_pressure(&mut self, k: usize, p: f64) -> bool {
        match &mut self.walls[k].control {
            WallControl::Stress { pressure, .. } => {
                *pressure = p;
                true
            }
            _ => false,
        }
    }

    /// The origin (offset, time) wall `k`'s prescribed path is measured from.
    pub fn wall_path_origin(&self, k: usize) -> (f64, f64) {
        self.path_origins[k]
    }

    /// Gives wall `k` a new control whose prescribed path is measured from `origin` (offset m,
    /// time s) instead of from where the wall is now: a protocol that re-times a path keeps the
    /// wall where it is by choosing the origin ([`crate::experiments::biaxial::Loading::set_period`]).
    pub fn set_wall_path(&mut self, k: usize, control: WallControl, origin: (f64, f64)) {
        self.walls[k].control = control;
        self.path_origins[k] = origin;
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
}
