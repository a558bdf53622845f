//! The kinematic fields a recording colours the disks by: non-affine displacement and the local
//! strain of the coarse-grained displacement field, against motions whose answer is known.

use dem::io::scenario::generate::random_disks;
use dem::io::scenario::Scenario;
use dem::measure::fields::{self, BoxFrame, Neighbourhoods};
use dem::model::walls::WallControl;
use dem::DVec2;

/// 400 random disks in a 6 cm box (area fraction 0.38) (reference positions) and their mean diameter.
fn packing() -> (Vec<DVec2>, f64) {
    let (pos, radius) =
        random_disks(400, 0.5e-3, 1.5e-3, DVec2::ZERO, DVec2::new(0.06, 0.06), 11).unwrap();
    let d = 2.0 * radius.iter().sum::<f64>() / radius.len() as f64;
    (pos, d)
}

#[test]
fn non_affine_displacement_vanishes_when_the_packing_moves_with_the_walls() {
    // The biaxial box of the small test scenario: move its right and top walls (2 % stretch,
    // 3 % compression) and every disk with the affine map of the box.
    let s = Scenario::load("tests/data/small-biaxial.toml").unwrap();
    let mut w = s.world();
    let b0 = BoxFrame::of_walls(&w.walls).expect("the biaxial walls form a box");
    let x0 = w.particles.pos.clone();
    for (k, travel) in [
        (1usize, -0.02 * (b0.right - b0.left)),
        (3, 0.03 * (b0.top - b0.bottom)),
    ] {
        w.set_wall_control(k, WallControl::Fixed);
        w.walls[k].offset += travel;
    }
    let b1 = BoxFrame::of_walls(&w.walls).unwrap();
    assert!(
        (b1.right - b0.right) > 0.0 && (b1.top - b0.top) < 0.0,
        "the walls moved"
    );
    for p in w.particles.pos.iter_mut() {
        *p = b0.affine_to(&b1, *p);
    }
    let u = fields::non_affine_displacement(&x0, &w.particles.pos, Some((b0, b1)));
    let worst = u.iter().map(|v| v.length()).fold(0.0, f64::max);
    assert!(
        worst < 1e-15,
        "non-affine displacement {worst:e} m for an affine motion"
    );
    // Without the box's motion subtracted, the same field is the full displacement (≈ 1 mm).
    let plain = fields::non_affine_displacement(&x0, &w.particles.pos, None);
    assert!(plain.iter().map(|v| v.length()).fold(0.0, f64::max) > 1e-4);
    // A disk pushed off the affine field shows exactly its own extra displacement.
    let kick = DVec2::new(3e-5, -2e-5);
    w.particles.pos[7] += kick;
    let u = fields::non_affine_displacement(&x0, &w.particles.pos, Some((b0, b1)));
    assert!((u[7] - kick).length() < 1e-15);
    assert!(u
        .iter()
        .enumerate()
        .all(|(i, v)| i == 7 || v.length() < 1e-15));
}

#[test]
fn local_strain_of_a_simple_shear_is_the_imposed_shear() {
    let (x0, d) = packing();
    let hoods = Neighbourhoods::new(&x0, 3.0 * d);
    let gamma = 0.04;
    let now: Vec<DVec2> = x0
        .iter()
        .map(|p| *p + DVec2::new(gamma * p.y, 0.0))
        .collect();
    let e = fields::local_strain(&x0, &now, &hoods);
    let mut checked = 0;
    for (i, e) in e.iter().enumerate() {
        if hoods.of(i).len() < 3 {
            continue;
        }
        checked += 1;
        assert!((e.xz - 0.5 * gamma).abs() < 1e-12, "ε_xz = {} at {i}", e.xz);
        assert!(
            e.xx.abs() < 1e-12 && e.zz.abs() < 1e-12,
            "no stretch at {i}: {e:?}"
        );
        assert!(
            (e.shear() - gamma).abs() < 1e-12,
            "γ_max = {} at {i}",
            e.shear()
        );
    }
    assert!(
        checked > 390,
        "nearly every disk has a neighbourhood ({checked})"
    );
}

#[test]
fn local_strain_of_a_uniaxial_compression_is_the_imposed_strain() {
    let (x0, d) = packing();
    let hoods = Neighbourhoods::new(&x0, 3.0 * d);
    let (exx, ezz) = (0.01, -0.03);
    let now: Vec<DVec2> = x0
        .iter()
        .map(|p| DVec2::new(p.x * (1.0 + exx), p.y * (1.0 + ezz)))
        .collect();
    for (i, e) in fields::local_strain(&x0, &now, &hoods).iter().enumerate() {
        if hoods.of(i).len() >= 3 {
            assert!((e.xx - exx).abs() < 1e-12 && (e.zz - ezz).abs() < 1e-12 && e.xz.abs() < 1e-12);
            assert!((e.volumetric() - (exx + ezz)).abs() < 1e-12);
            assert!((e.shear() - (exx - ezz).abs()).abs() < 1e-12);
        }
    }
}

#[test]
fn local_strain_finds_a_shear_band() {
    // u_x = γ (z − z_b) inside a band of half-width h about z_b = 3 cm, constant outside: the
    // local shear strain is γ in the band and zero a coarse-graining radius away from it.
    let (x0, d) = packing();
    let radius = 2.0 * d;
    let hoods = Neighbourhoods::new(&x0, radius);
    let (gamma, zb, h) = (0.1, 0.03, 0.006);
    let now: Vec<DVec2> = x0
        .iter()
        .map(|p| *p + DVec2::new(gamma * (p.y - zb).clamp(-h, h), 0.0))
        .collect();
    let e = fields::local_strain(&x0, &now, &hoods);
    let (mut inside, mut outside) = (0, 0);
    for (i, p) in x0.iter().enumerate() {
        if hoods.of(i).len() < 3 {
            continue;
        }
        let dist = (p.y - zb).abs();
        if dist + radius < h {
            assert!(
                (e[i].shear() - gamma).abs() < 1e-12,
                "in the band at z = {}",
                p.y
            );
            inside += 1;
        } else if dist > h + radius {
            assert!(e[i].shear() < 1e-12, "outside the band at z = {}", p.y);
            outside += 1;
        }
    }
    assert!(
        inside > 10 && outside > 100,
        "{inside} inside, {outside} outside"
    );
}

#[test]
fn neighbourhoods_hold_exactly_the_disks_within_the_radius() {
    let (x0, d) = packing();
    let r = 2.5 * d;
    let hoods = Neighbourhoods::new(&x0, r);
    for i in 0..x0.len() {
        let mut want: Vec<u32> = (0..x0.len() as u32)
            .filter(|&j| j as usize != i && (x0[j as usize] - x0[i]).length() < r)
            .collect();
        let mut got = hoods.of(i).to_vec();
        want.sort_unstable();
        got.sort_unstable();
        assert_eq!(got, want, "neighbourhood of {i}");
    }
}

#[test]
fn coordination_counts_each_contact_on_both_disks() {
    let pairs = [[0u32, 1], [0, 2], [1, 2], [2, 3]];
    let overlaps = [1e-6, 0.0, 2e-6, 3e-7];
    let z = dem::engine::world::health::coordination(4, &pairs, overlaps.into_iter());
    assert_eq!(z, vec![1, 2, 2, 1]);
}
