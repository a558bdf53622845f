//! The health of a world: its energies, what each pair does, whether its state is consistent
//! and its contacts crowd the time step; the checks that stop a run that goes wrong.

use glam::DVec2;

use crate::engine::blocks;
use crate::engine::diagnostics::{Diagnosis, Failure};
use crate::engine::forces;
use crate::model::contact;
use crate::model::particles::Particles;
use crate::model::walls::{self, WallControl};

use super::World;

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

impl World {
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

/// A warning when the contacts of one disk make the stability bound tighter than the time
/// step: a disk with Z contacts vibrates up to √Z times faster than a pair (Gershgorin on the
/// contact stiffness), so the bound becomes Δt_pair/√Z. `None` while Δt is below it.
pub fn multi_contact_warning(w: &World, dt_pair_bound: f64) -> Option<String> {
    let z = coordination(
        w.particles.len(),
        &w.pairs.pairs,
        w.outcomes().iter().map(|o| o.overlap),
    );
    let (i, &zmax) = z.iter().enumerate().max_by_key(|(_, &z)| z)?;
    let i = w.particles.id_of(i);
    let bound = dt_pair_bound / (zmax.max(1) as f64).sqrt();
    (w.settings.dt > bound).then(|| {
        format!(
            "at step {}, particle {i} has {zmax} contacts: the multi-contact stability bound Δt_pair/√Z = {bound:.3e} s is below dt = {:.3e} s; if the run blows up, use dt ≤ {:.3e} s",
            w.step,
            w.settings.dt,
            0.5 * bound
        )
    })
}

/// Number of touching contacts of every particle (particle–particle only), from the pair list
/// and the overlaps of the last step.
pub fn coordination(n: usize, pairs: &[[u32; 2]], overlaps: impl Iterator<Item = f64>) -> Vec<u32> {
    let mut z = vec![0u32; n];
    for (&[i, j], d) in pairs.iter().zip(overlaps) {
        if d > 0.0 {
            z[i as usize] += 1;
            z[j as usize] += 1;
        }
    }
    z
}
