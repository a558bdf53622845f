//! The optimisations, behind one door: [`Kernels`] runs the stages' kernels in the machine code a
//! world asks for — the reference kernels of [`crate::engine`] (baseline), or their AVX2 and
//! AVX-512 forms ([`pair_lanes`], [`kick_lanes`]) — and the fused sweep over blocks ([`sweep`]) on
//! helper threads that stay awake for a run ([`team`]). Each reproduces the reference kernels bit
//! for bit (the same operations in the same order, no fused multiply-adds), so a world's choice
//! changes its speed, never its trajectory (`tests/determinism.rs`).

pub mod encoding;
pub mod kick_lanes;
pub mod pair_lanes;
pub mod schedule;
pub mod sweep;
pub mod team;

use glam::DVec2;
use rayon::prelude::*;

use crate::engine::blocks::{self, Ahead, Block, Deferred, PairArrays, PairState, BLOCK};
use crate::engine::integrate::{self, KickArgs};
use crate::model::contact::{NormalLaw, TangentialLaw};
use crate::model::particles::Particles;
use encoding::Encoding;

/// The kernels a world runs: the machine code of its pair loop and kicks. Chosen per world (the
/// best the CPU has by default), so two worlds in one process may differ and no test needs a
/// process-wide switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kernels {
    /// The machine code of the pair loop and the kicks.
    pub encoding: Encoding,
}

impl Default for Kernels {
    fn default() -> Self {
        Kernels {
            encoding: Encoding::best(),
        }
    }
}

impl Kernels {
    /// The best kernels this CPU runs, at most `limit` (`Encoding::Baseline`: the reference
    /// kernels).
    pub fn at_most(limit: Encoding) -> Self {
        Kernels {
            encoding: Encoding::at_most(limit),
        }
    }

    /// Stages 1–2 in one pass over the particles: the first half kick v += F/m·Δt/2 (ω += τ/I·Δt/2
    /// when `rotation`) and the drift x += v·Δt, θ += ω·Δt. The forces (torques when `rotation`)
    /// are cleared in the same pass for stage 4 to add into. Returns the largest squared speed
    /// |v(t+Δt/2)|² (so no particle moved more than its root times Δt). The same operations as a
    /// separate kick and drift, so the result is identical; only the memory traffic is less.
    /// `kicks` = 2 applies the previous step's second half kick first (the same addition, in the
    /// same pass).
    ///
    /// The particles go in chunks of [`MIN_LEN`] (over the threads when there are several), each
    /// through loops over plain f64 arrays — with AVX-512 when the CPU has it and
    /// [`crate::engine::fast::encoding::Encoding`] allows it (the translation written out four
    /// disks at a time; benches/LOG.md), the same
    /// operations either way (a maximum does not depend on the order it is taken in), so the result
    /// is too.
    pub fn kick_drift(&self, p: &mut Particles, dt: f64, rotation: bool, kicks: u32) -> f64 {
        let encoding = self.encoding;
        let chunks = integrate::kick_chunks(p, dt, rotation, kicks);
        let run = |args: KickArgs<'_>| args.run(encoding);
        if rayon::current_num_threads() == 1 || chunks.len() == 1 {
            chunks.into_iter().map(run).fold(0.0, f64::max)
        } else {
            chunks.into_par_iter().map(run).reduce(|| 0.0, f64::max)
        }
    }

    /// All pair forces added to `force`/`torque` (zero on entry; torques only with friction), the
    /// deferred shares included. With `keep_pair_forces` each pair's force is also stored in the
    /// pair list for outputs; [`crate::engine::world::World::run`] asks for it only on its last step (no one
    /// looks in between), which saves a store stream of 16 B per pair on every other step.
    ///
    /// Returns true when some pair overlaps by more than the limit δ > limit·min(a_i, a_j) or has a
    /// position that is not finite: the caller then looks for the worst pair. `flag_overlap` is the
    /// limit times the smallest radius: a pair below it is below its own limit, so the loop
    /// compares once per pair and tests the pair's own limit only beyond it.
    #[allow(clippy::too_many_arguments)]
    pub fn pair_forces<N: NormalLaw, T: TangentialLaw>(
        &self,
        normal: &N,
        tangential: &T,
        state: PairState<'_>,
        arrays: PairArrays<'_>,
        force: &mut [DVec2],
        torque: &mut [f64],
        workspace: &mut Workspace,
        dt: f64,
        (overlap_limit, flag_overlap): (f64, f64),
        keep_pair_forces: bool,
    ) -> bool {
        let blocks = arrays.block_start.len() - 1;
        // The pair loop defers only shares whose j it has indexed in `state`: within the forces
        // (and torques) the deferred pass below adds to.
        assert!(
            state.base + state.pos.len() <= force.len()
                && (!T::ACTIVE || torque.len() == force.len()),
            "the pair state and the forces cover the same particles"
        );
        workspace.deferred.resize_with(blocks, Vec::new);
        // Split every array at the block boundaries: each task gets its own slices.
        let mut tasks = Vec::with_capacity(blocks);
        let parts = blocks::split_pairs(arrays, &mut workspace.deferred);
        let slices = blocks::split_forces(&mut *force, &mut *torque, T::ACTIVE);
        for (b, (part, (f, t))) in parts.zip(slices).enumerate() {
            tasks.push(Block {
                ahead: Ahead::default(),
                first: b * BLOCK,
                pairs: part.pairs,
                history: part.history,
                live: part.live,
                pair_force: part.pair_force,
                force: f,
                torque: t,
                deferred: part.deferred,
            });
        }
        let encoding = self.encoding;
        let run = |b: Block<'_>| {
            let args = (normal, tangential, state, dt, overlap_limit, flag_overlap);
            b.run_encoded(args, encoding, keep_pair_forces)
        };
        let flagged = blocks::any_flagged(tasks, run);
        // SAFETY: every j was indexed in `state` by the pair loop, so it is within `force` and
        // `torque` (asserted above), which are borrowed mutably here: nothing else touches them.
        unsafe { blocks::add_deferred(&workspace.deferred, force, torque, T::ACTIVE) };
        flagged
    }
}

/// Working memory of the kernels, kept between steps so that no step allocates: one deferred
/// list per block and the sweep's progress record. Never part of a world's state.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    deferred: Vec<Vec<Deferred>>,
    progress: schedule::Progress,
}

impl Workspace {
    /// The deferred lists (one per block) and the sweep's progress record.
    pub(crate) fn parts(
        &mut self,
        blocks: usize,
    ) -> (&mut Vec<Vec<Deferred>>, &mut schedule::Progress) {
        self.deferred.resize_with(blocks, Vec::new);
        self.progress.resize(blocks);
        (&mut self.deferred, &mut self.progress)
    }
}
