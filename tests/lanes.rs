//! The vector lanes of the AVX-512 pair loop give, lane by lane, the scalar operations' results
//! bit for bit — including NaN, ±0 and infinities — and the laws' eight-lane forms equal their
//! scalar forms on random contacts (so the vector loop is the scalar loop, eight at a time); and
//! the 16-byte contact history both loops store keeps every bit of the plain one.
#![cfg(target_arch = "x86_64")]

use dem::model::contact::{
    CoulombFriction, FrictionLoad, LinearNormal, LudingNormal, NormalForce, NormalLaw,
    TangentialHistory, TangentialLaw,
};
use dem::simd::lanes::{M8, V8};
use proptest::prelude::*;

fn avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
}

/// A value from the awkward corners as often as from the bulk.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        -1e-6..1e-6f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MIN_POSITIVE),
    ]
}

fn lanes() -> impl Strategy<Value = [f64; 8]> {
    prop::array::uniform8(value())
}

fn x86_max(x: f64, y: f64) -> f64 {
    if x > y {
        x
    } else {
        y
    }
}

fn x86_min(x: f64, y: f64) -> f64 {
    if x < y {
        x
    } else {
        y
    }
}

fn same(a: [f64; 8], b: [f64; 8]) -> bool {
    a.iter()
        .zip(&b)
        .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn lane_arithmetic_equals_scalar_arithmetic_bit_for_bit(a in lanes(), b in lanes()) {
        if !avx512() {
            return Ok(());
        }
        // SAFETY: the CPU has AVX-512 F and DQ (checked above).
        let (va, vb) = unsafe { (V8::from_array(a), V8::from_array(b)) };
        let each = |f: fn(f64, f64) -> f64| std::array::from_fn::<f64, 8, _>(|k| f(a[k], b[k]));
        prop_assert!(same((va + vb).to_array(), each(|x, y| x + y)));
        prop_assert!(same((va - vb).to_array(), each(|x, y| x - y)));
        prop_assert!(same((va * vb).to_array(), each(|x, y| x * y)));
        prop_assert!(same((va / vb).to_array(), each(|x, y| x / y)));
        prop_assert!(same((-va).to_array(), each(|x, _| -x)));
        prop_assert!(same(va.sqrt().to_array(), each(|x, _| x.sqrt())));
        prop_assert!(same(va.abs().to_array(), each(|x, _| x.abs())));
        prop_assert!(same(va.copysign(vb).to_array(), each(f64::copysign)));
        // max/min: x86's `if a > b { a } else { b }`, what the scalar loop's helpers are.
        let (max, min) = (each(x86_max), each(x86_min));
        prop_assert!(same(va.max(vb).to_array(), max));
        prop_assert!(same(va.min(vb).to_array(), min));
        let test = |m: M8, f: fn(f64, f64) -> bool| (0..8).all(|k| m.get(k) == f(a[k], b[k]));
        prop_assert!(test(va.lt(vb), |x, y| x < y));
        prop_assert!(test(va.gt(vb), |x, y| x > y));
        prop_assert!(test(va.ge(vb), |x, y| x >= y));
        prop_assert!(test(va.is_nan(), |x, _| x.is_nan()));
        let m = va.lt(vb);
        prop_assert!(same(m.select(va, vb).to_array(), min));
    }

    #[test]
    fn the_laws_on_eight_lanes_equal_the_laws_lane_by_lane(
        delta in prop::array::uniform8(-1e-5..1e-4f64),
        vn in prop::array::uniform8(-1.0..1.0f64),
        vt in prop::array::uniform8(-1.0..1.0f64),
        dmax in prop::array::uniform8(0.0..1e-4f64),
        xi in prop::array::uniform8(-1e-5..1e-5f64),
        sliding in any::<u8>(),
        a12 in prop::array::uniform8(5e-4..3e-3f64),
    ) {
        if !avx512() {
            return Ok(());
        }
        let normals = [
            LudingNormal::new(5e4, 1e5, 2e4, 0.1, None),
            LudingNormal::new(5e4, 1e5, 0.0, 0.1, None),
            LudingNormal::new(5e4, 1e5, 2e4, 0.1, Some(0.05)),
        ];
        let friction = crate::support::coulomb(2e4, 0.5, 0.4);
        let frictions = [
            friction,
            CoulombFriction { load: FrictionLoad::AbsoluteNet, ..friction },
            CoulombFriction { kt: 0.0, ..friction },
        ];
        // SAFETY: the CPU has AVX-512 F and DQ (checked above).
        let v = |a: [f64; 8]| unsafe { V8::from_array(a) };
        let linear = LinearNormal { k: 1e5, gamma: 0.1 };
        let mut m = v(dmax);
        let (t, _) = linear.force_v8(v(delta), v(vn), v(a12), &mut m);
        let scalar: [f64; 8] =
            std::array::from_fn(|k| linear.force(delta[k], vn[k], a12[k], &mut 0.0).total);
        prop_assert!(same(t.to_array(), scalar));
        for law in normals {
            let mut m = v(dmax);
            let (total, adhesion) = law.force_v8(v(delta), v(vn), v(a12), &mut m);
            let mut dm = dmax;
            let f: [NormalForce; 8] =
                std::array::from_fn(|k| law.force(delta[k], vn[k], a12[k], &mut dm[k]));
            prop_assert!(same(total.to_array(), f.map(|f| f.total)), "{law:?} total");
            prop_assert!(same(adhesion.to_array(), f.map(|f| f.adhesion)), "{law:?} adhesion");
            prop_assert!(same(m.to_array(), dm), "{law:?} δmax");
            for fr in frictions {
                let (mut x, mut s) = (v(xi), M8(sliding));
                let ft = fr.force_v8((total, adhesion), v(vt), 2e-7, &mut x, &mut s);
                for k in 0..8 {
                    let mut h = TangentialHistory { xi: xi[k], sliding: sliding >> k & 1 == 1 };
                    let f = fr.force(f[k], vt[k], 2e-7, &mut h);
                    prop_assert_eq!(ft.to_array()[k].to_bits(), f.ft.to_bits(), "{:?} ft", fr);
                    prop_assert_eq!(x.to_array()[k].to_bits(), h.xi.to_bits(), "{:?} ξ", fr);
                    prop_assert_eq!(s.get(k), h.sliding, "{:?} sliding", fr);
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_packed_contact_history_keeps_every_bit(
        delta_max in prop_oneof![0.0..1e-3f64, Just(0.0), Just(f64::MIN_POSITIVE)],
        xi in prop_oneof![-1e-4..1e-4f64, Just(0.0), Just(-0.0)],
        sliding in any::<bool>(),
    ) {
        use dem::model::contact::{ContactHistory, PackedHistory};
        let h = ContactHistory { delta_max, tangential: TangentialHistory { xi, sliding } };
        let back = PackedHistory::pack(h).unpack();
        prop_assert_eq!(back.delta_max.to_bits(), delta_max.to_bits());
        prop_assert_eq!(back.tangential.xi.to_bits(), xi.to_bits());
        prop_assert_eq!(back.tangential.sliding, sliding);
        prop_assert_eq!(std::mem::size_of::<PackedHistory>(), 16);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_largest_force_of_a_block_is_the_same_in_every_encoding_and_ignores_nan(
        forces in prop::collection::vec((value(), value()), 0..40),
    ) {
        use dem::engine::fast::encoding::max_length2;
        use dem::engine::fast::encoding::Encoding;
        let forces: Vec<glam::DVec2> =
            forces.into_iter().map(|(x, y)| glam::DVec2::new(x, y)).collect();
        // What the sweep's bound needs: the largest |F|² that is not NaN (0 when none is).
        let expected = forces
            .iter()
            .map(|f| f.length_squared())
            .filter(|x| !x.is_nan())
            .fold(0.0, f64::max);
        prop_assert_eq!(max_length2(&forces, Encoding::Baseline).to_bits(), expected.to_bits());
        if avx512() {
            prop_assert_eq!(max_length2(&forces, Encoding::Avx512).to_bits(), expected.to_bits());
        }
    }
}
