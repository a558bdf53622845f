//! The step of the predicted scheme ([`crate::engine::predicted`]), stage by stage as the
//! reference step ([`super::step`]), with its own kick, force and wall-velocity stages:
//!
//! 1. first half kick, the predicted velocities ṽ(t + Δt) and ω̃ (the walls': their own);
//! 2. drift;
//! 3. the neighbour list, as the reference step;
//! 4. forces at x(t + Δt), dissipative parts on ṽ: (a) the walls' contacts, (b) the pairs,
//!    then (e) the located switches' impulses onto the velocities, (c) gravity and (d) the
//!    stress-controlled walls' accelerations (their damping on ṽ_w);
//! 5. second half kick;
//! 6. bookkeeping and the blow-up checks, as the reference step.
//!
//! It never sweeps (no fused stages, no vector lanes): a step of its own, measured by `dem bench`.

use crate::dispatch_law;
use crate::engine::diagnostics::Diagnosis;
use crate::engine::integrate;
use crate::engine::predicted::{self, pairs::State, Switch};
use crate::model::walls::WallControl;

use super::{unknown_bounds, World};

impl World {
    /// One step of the predicted scheme; `pending_kick` and `defer_kick` as in the reference
    /// step (the same two half kicks, joined in one pass inside a run).
    pub(super) fn advance_predicted(
        &mut self,
        pending_kick: bool,
        defer_kick: bool,
    ) -> Result<(), Diagnosis> {
        let dt = self.settings.dt;
        // 1–2 for the walls (and the clock), then their predicted velocities: a path's
        // central difference around the new time.
        let rotation = self.begin_step(dt);
        self.predict_walls(dt);
        // 1–2.
        let kicks = if pending_kick { 2 } else { 1 };
        let max_speed2 =
            predicted::kick::kick_drift(&mut self.particles, &mut self.scheme, dt, rotation, kicks);
        self.move_bound += max_speed2.sqrt() * dt;
        // 3.
        if self.neighbours_stale() {
            self.rebuild_neighbours();
        }
        // 4a–e, c–d.
        let flagged = self.predicted_forces(!defer_kick);
        self.last_bounds = unknown_bounds();
        self.torque_stale |= rotation;
        // 5.
        if !defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        self.kick_walls(dt);
        // 6.
        self.account_work(dt);
        let checked = self.check_overlaps(flagged);
        if checked.is_err() && defer_kick {
            integrate::half_kick(&mut self.particles, dt, rotation);
        }
        checked
    }

    /// Each wall's velocity along its normal predicted at t + Δt: a stress wall's half-step
    /// velocity plus a(t)·Δt/2; a wall on a path, the central difference of the path around
    /// t + Δt; any other, its velocity.
    fn predict_walls(&mut self, dt: f64) {
        // Called after the clock advanced: t + 2Δt is the step after this one.
        let t2 = self.time_at(self.step + 1);
        let work = &mut self.scheme.wall_velocity;
        work.clear();
        for (w, &(u0, t0)) in self.walls.iter().zip(&self.path_origins) {
            let v = match w.control {
                WallControl::Stress { .. } => w.velocity + w.acceleration * 0.5 * dt,
                _ => match w.prescribed_offset(t2, u0, t0) {
                    Some(u2) => 0.5 * w.velocity + 0.5 * (u2 - w.offset) / dt,
                    None => w.velocity,
                },
            };
            work.push(v);
        }
    }

    /// The velocity a stress wall's damping sees: the predicted one under the predicted
    /// scheme, the half-step one under velocity Verlet.
    pub(super) fn damping_velocity(&self, k: usize) -> f64 {
        match self.scheme.wall_velocity.get(k) {
            Some(&v)
                if self.settings.integrator == crate::model::timestep::Integrator::Predicted =>
            {
                v
            }
            _ => self.walls[k].velocity,
        }
    }

    /// Stage 4 of the predicted scheme; returns whether a pair was flagged.
    fn predicted_forces(&mut self, keep_pair_forces: bool) -> bool {
        let dt = self.settings.dt;
        let limits = self.overlap_limits();
        let law = self.law;
        let p = &mut self.particles;
        let work = &mut self.scheme;
        let (pred_vel, pred_omega) = (
            std::mem::take(&mut work.vel),
            std::mem::take(&mut work.omega),
        );
        let state = State {
            pos: &p.pos,
            vel: &p.vel,
            pred_vel: &pred_vel,
            omega: &p.omega,
            pred_omega: &pred_omega,
            radius: &p.radius,
        };
        // 4a.
        predicted::walls::wall_contacts(
            &mut self.walls,
            state,
            (&mut p.force, &mut p.torque),
            work,
            dt,
        );
        // 4b.
        let (arrays, _) = self.pairs.arrays();
        let flagged = dispatch_law!(law, |n, t| predicted::pairs::pair_forces(
            n,
            t,
            state,
            arrays,
            &mut p.force,
            &mut p.torque,
            work,
            dt,
            limits,
            keep_pair_forces
        ));
        (work.vel, work.omega) = (pred_vel, pred_omega);
        // 4e.
        self.apply_switches(dt);
        // 4c–d.
        self.body_forces_and_wall_accelerations();
        flagged
    }

    /// The located switches' impulses (correction·Δt/2) onto the half-step velocities, in the
    /// order of the lists: pairs by block, then walls.
    fn apply_switches(&mut self, dt: f64) {
        let h = 0.5 * dt;
        let rotation = self.rotating();
        let p = &mut self.particles;
        for s in self.scheme.switches() {
            let i = s.i as usize;
            p.vel[i] += s.force * (h * p.inv_mass[i]);
            if rotation {
                p.omega[i] += s.torque.0 * h * p.inv_inertia[i];
            }
            if s.j < Switch::WALL {
                let j = s.j as usize;
                p.vel[j] -= s.force * (h * p.inv_mass[j]);
                if rotation {
                    p.omega[j] += s.torque.1 * h * p.inv_inertia[j];
                }
            } else {
                let w = &mut self.walls[(s.j - Switch::WALL) as usize];
                if let WallControl::Stress { mass, .. } = w.control {
                    w.velocity -= s.force.dot(w.normal) * h / mass;
                }
            }
        }
    }

    /// The switches located in the last step: where, the impulse they added, the normal force
    /// at each (empty under velocity Verlet).
    pub fn switches(&self) -> Vec<Switch> {
        self.scheme.switches().copied().collect()
    }
}
