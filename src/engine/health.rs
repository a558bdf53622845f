//! Health of a running world: how many contacts each disk has, and the warning when they make
//! the stability bound tighter than the time step.

use crate::engine::world::World;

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
