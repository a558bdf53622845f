//! Kinematic fields in which a shear band shows: displacement relative to the affine motion the
//! walls impose, and the local strain of a coarse-grained displacement field.
//!
//! Both are measured from a reference configuration (the start of a phase: the loading of a
//! biaxial test, or the first recorded frame). Strains are small-strain tensors of the best-fit
//! local displacement gradient, with the program's sign convention for the *field* values:
//! ε = ½(∇u + ∇uᵀ), extension positive (as for the box strains, ε = (L − L0)/L0).

use glam::DVec2;

/// An axis-aligned box given by its left, right, bottom and top wall positions, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxFrame {
    /// Left wall x, m.
    pub left: f64,
    /// Right wall x, m.
    pub right: f64,
    /// Bottom wall z, m.
    pub bottom: f64,
    /// Top wall z, m.
    pub top: f64,
}

impl BoxFrame {
    /// The box of four walls whose inward normals are +x (left), −x (right), +z (bottom) and
    /// −z (top), in any order; `None` for any other set of walls.
    pub fn of_walls(walls: &[crate::model::walls::Wall]) -> Option<BoxFrame> {
        let (lo, hi) = crate::model::walls::BoxWalls::of(walls)?.corners(walls);
        let b = BoxFrame {
            left: lo.x,
            right: hi.x,
            bottom: lo.y,
            top: hi.y,
        };
        (b.right > b.left && b.top > b.bottom).then_some(b)
    }

    /// The side of the box a wall with inward normal `normal` lies on, as a segment.
    pub fn side(&self, normal: DVec2) -> Option<[DVec2; 2]> {
        let (l, r, b, t) = (self.left, self.right, self.bottom, self.top);
        let c = |x, y| DVec2::new(x, y);
        if (normal - DVec2::X).length() < 1e-9 {
            Some([c(l, b), c(l, t)])
        } else if (normal + DVec2::X).length() < 1e-9 {
            Some([c(r, b), c(r, t)])
        } else if (normal - DVec2::Y).length() < 1e-9 {
            Some([c(l, b), c(r, b)])
        } else if (normal + DVec2::Y).length() < 1e-9 {
            Some([c(l, t), c(r, t)])
        } else {
            None
        }
    }

    /// The affine map that takes `self` onto `now`: x ↦ now.left + (x − left)·W'/W, same in z.
    pub fn affine_to(&self, now: &BoxFrame, x: DVec2) -> DVec2 {
        let sx = (now.right - now.left) / (self.right - self.left);
        let sz = (now.top - now.bottom) / (self.top - self.bottom);
        DVec2::new(
            now.left + (x.x - self.left) * sx,
            now.bottom + (x.y - self.bottom) * sz,
        )
    }
}

/// Non-affine displacement of every particle: its displacement since `reference` minus the
/// displacement the affine motion of the box (from `box_ref` to `box_now`) would have given it,
/// m. Without a box (`None`), the affine part is zero: the field is the plain displacement.
pub fn non_affine_displacement(
    reference: &[DVec2],
    now: &[DVec2],
    boxes: Option<(BoxFrame, BoxFrame)>,
) -> Vec<DVec2> {
    reference
        .iter()
        .zip(now)
        .map(|(&x0, &x)| match boxes {
            Some((b0, b1)) => x - b0.affine_to(&b1, x0),
            None => x - x0,
        })
        .collect()
}

/// A symmetric 2D strain tensor (dimensionless, extension positive).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Strain {
    /// ε_xx.
    pub xx: f64,
    /// ε_zz.
    pub zz: f64,
    /// ε_xz (tensorial: half the engineering shear strain).
    pub xz: f64,
}

impl Strain {
    /// The maximum engineering shear strain, γ_max = √((ε_xx − ε_zz)² + (2 ε_xz)²): the
    /// difference of the principal strains. For a simple shear u = (γ z, 0) it is γ.
    pub fn shear(&self) -> f64 {
        ((self.xx - self.zz).powi(2) + (2.0 * self.xz).powi(2)).sqrt()
    }

    /// Volumetric strain ε_xx + ε_zz.
    pub fn volumetric(&self) -> f64 {
        self.xx + self.zz
    }
}

/// The neighbourhoods of a coarse-grained strain field: for each particle, the particles whose
/// reference centres lie within `radius` of its own (itself excluded). Built once per reference.
#[derive(Clone, Debug, Default)]
pub struct Neighbourhoods {
    /// CSR offsets into `members`, one more than particles.
    pub offsets: Vec<u32>,
    /// Neighbour indices.
    pub members: Vec<u32>,
}

impl Neighbourhoods {
    /// Neighbourhoods of radius `radius` (m) around the reference centres.
    pub fn new(reference: &[DVec2], radius: f64) -> Self {
        let n = reference.len();
        // Every particle is given radius/2: the cell search then finds pairs closer than radius.
        let half = vec![0.5 * radius; n];
        let pairs = crate::engine::neighbours::candidate_pairs(reference, &half, 0.0);
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut members = vec![0u32; count[n] as usize];
        for &[i, j] in &pairs {
            members[fill[i as usize] as usize] = j;
            fill[i as usize] += 1;
            members[fill[j as usize] as usize] = i;
            fill[j as usize] += 1;
        }
        Neighbourhoods {
            offsets: count,
            members,
        }
    }

    /// The neighbours of particle `i`.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.members[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// Local strain of every particle: the displacement gradient G that best maps the reference
/// separations X_j − X_i of its neighbourhood onto their displacements u_j − u_i (least squares,
/// Falk & Langer's construction), symmetrised. A particle with fewer than two neighbours, or
/// with all of them on a line, gets zero.
pub fn local_strain(reference: &[DVec2], now: &[DVec2], hoods: &Neighbourhoods) -> Vec<Strain> {
    (0..reference.len())
        .map(|i| {
            let (x0, u0) = (reference[i], now[i] - reference[i]);
            // Normal equations: G · A = B with A = Σ X Xᵀ, B = Σ U Xᵀ.
            let (mut a, mut b) = ([0.0f64; 3], [0.0f64; 4]);
            for &j in hoods.of(i) {
                let j = j as usize;
                let x = reference[j] - x0;
                let u = (now[j] - reference[j]) - u0;
                a[0] += x.x * x.x;
                a[1] += x.x * x.y;
                a[2] += x.y * x.y;
                b[0] += u.x * x.x;
                b[1] += u.x * x.y;
                b[2] += u.y * x.x;
                b[3] += u.y * x.y;
            }
            let det = a[0] * a[2] - a[1] * a[1];
            if hoods.of(i).len() < 2 || det <= 1e-12 * (a[0] + a[2]).powi(2) {
                return Strain::default();
            }
            // A⁻¹ = [a2 −a1; −a1 a0]/det; G = B A⁻¹ (rows: u_x, u_z; columns: ∂x, ∂z).
            let gxx = (b[0] * a[2] - b[1] * a[1]) / det;
            let gxz = (b[1] * a[0] - b[0] * a[1]) / det;
            let gzx = (b[2] * a[2] - b[3] * a[1]) / det;
            let gzz = (b[3] * a[0] - b[2] * a[1]) / det;
            Strain {
                xx: gxx,
                zz: gzz,
                xz: 0.5 * (gxz + gzx),
            }
        })
        .collect()
}
