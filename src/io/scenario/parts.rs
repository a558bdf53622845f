//! The parts of a scenario: its contact law, its particles (listed or generated) and its walls
//! (listed, or the biaxial box), each checked field by field.

use glam::DVec2;

use crate::model::contact::{
    check_cohesion, check_friction, ContactLaw, CoulombFriction, LinearNormal, LudingNormal,
    NormalModel,
};
use crate::model::particles::Particles;
use crate::model::units::short;
use crate::model::walls::{box_walls, BoxWalls, Wall, WallControl, WallLength};

use super::*;

impl Ctx {
    pub(super) fn contact_law(&self, c: &ContactSpec) -> Res<ContactLaw> {
        let gamma = self.non_negative(
            "contact.gamma_n",
            c.gamma_n.unwrap_or(0.0),
            "the normal dashpot in kg/s",
        )?;
        let normal = match c.law {
            LawKind::Linear => {
                for (name, v) in [("k1", c.k1), ("k2", c.k2), ("kc", c.kc), ("phi_f", c.phi_f)] {
                    if v.is_some() {
                        return Err(self.err(&format!("contact.{name}"), format!("`{name}` belongs to Luding's law, but law = \"linear\""), "set law = \"luding\" to use k1, k2, kc, phi_f, or remove the field and give the linear stiffness `k`"));
                    }
                }
                let k = self.require(
                    "contact.k",
                    c.k,
                    "the linear law needs its stiffness: add k = 1e5 (N/m) to [contact]",
                )?;
                NormalModel::Linear(LinearNormal {
                    k: self.positive("contact.k", k, "the spring stiffness in N/m")?,
                    gamma,
                })
            }
            LawKind::Luding => {
                if c.k.is_some() {
                    return Err(self.err(
                        "contact.k",
                        "`k` belongs to the linear law, but law = \"luding\"",
                        "give k1 (loading) and k2 (unloading) instead, or set law = \"linear\"",
                    ));
                }
                let k1 = self.require(
                    "contact.k1",
                    c.k1,
                    "Luding's law needs the loading stiffness: add k1 = 5e4 (N/m) to [contact]",
                )?;
                let k2 = self.require(
                    "contact.k2",
                    c.k2,
                    "Luding's law needs the unloading stiffness: add k2 = 1e5 (N/m) to [contact]",
                )?;
                let k1 = self.positive("contact.k1", k1, "the loading stiffness in N/m")?;
                let k2 = self.positive("contact.k2", k2, "the un-/reloading stiffness in N/m")?;
                if k1 > k2 {
                    return Err(self.err("contact.k1", format!("k1 = {k1:e} N/m is larger than k2 = {k2:e} N/m"), "Luding's law needs k1 ≤ k2 (plastic loading is softer than elastic unloading): swap them or lower k1; k1 = k2 is a purely elastic contact"));
                }
                let kc =
                    check_cohesion(c.kc.unwrap_or(0.0)).map_err(|e| self.law_error(e, None))?;
                if let Some(phi) = c.phi_f {
                    if !(phi > 0.0 && phi <= 1.0) {
                        return Err(self.err("contact.phi_f", format!("phi_f = {} is outside (0, 1]", short(phi)), "phi_f is the plastic-flow depth relative to a12, typically 0.05; remove it for a constant k2"));
                    }
                    if k1 == k2 {
                        return Err(self.err(
                            "contact.phi_f",
                            "phi_f needs k1 < k2 (with k1 = k2 there is no plastic range to limit)",
                            "remove phi_f, or set k1 < k2",
                        ));
                    }
                }
                NormalModel::Luding(LudingNormal::new(k1, k2, kc, gamma, c.phi_f))
            }
        };
        let (mu_s, mu_d, mu_field) = match (c.mu, c.mu_s, c.mu_d) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(self.err(
                    "contact.mu",
                    "`mu` and `mu_s`/`mu_d` are both set",
                    "give either mu (μs = μd) or both mu_s and mu_d",
                ))
            }
            (Some(mu), None, None) => (mu, mu, "contact.mu"),
            (None, Some(s), Some(d)) => (s, d, "contact.mu_s"),
            (None, Some(_), None) => {
                return Err(self.err(
                    "contact.mu_d",
                    "mu_s is set without mu_d",
                    "add mu_d (≤ mu_s), or use mu for μs = μd",
                ))
            }
            (None, None, Some(_)) => {
                return Err(self.err(
                    "contact.mu_s",
                    "mu_d is set without mu_s",
                    "add mu_s (≥ mu_d), or use mu for μs = μd",
                ))
            }
            (None, None, None) => (0.0, 0.0, "contact.mu"),
        };
        // (With `mu`, both coefficients are that one key.)
        let mu_given = (mu_field == "contact.mu").then_some("contact.mu");
        check_friction(mu_s, mu_d).map_err(|e| self.law_error(e, mu_given))?;
        let gamma_t = self.non_negative(
            "contact.gamma_t",
            c.gamma_t.unwrap_or(0.0),
            "the tangential dashpot in kg/s",
        )?;
        let friction = if mu_s > 0.0 {
            let kt = self.require("contact.kt", c.kt, "friction (mu > 0) needs a tangential spring: add kt (N/m) to [contact], e.g. kt = 0.2·k2 as in Luding (2008), or kt = 0 for viscous friction with gamma_t > 0")?;
            let kt = self.non_negative("contact.kt", kt, "the tangential stiffness in N/m")?;
            if kt == 0.0 && gamma_t == 0.0 {
                return Err(self.err(
                    "contact.kt",
                    "kt = 0 and gamma_t = 0: friction is on but no tangential force can arise",
                    "set kt > 0 (a tangential spring, e.g. 0.2·k2) or gamma_t > 0",
                ));
            }
            Some(CoulombFriction {
                kt,
                gamma_t,
                mu_s,
                mu_d,
                load: c.friction_load.unwrap_or_default(),
            })
        } else {
            if let Some(kt) = c.kt {
                self.non_negative("contact.kt", kt, "the tangential stiffness in N/m")?;
            }
            None
        };
        Ok(ContactLaw { normal, friction })
    }

    pub(super) fn particles(&self, p: &ParticlesSpec) -> Res<Particles> {
        let density = match p.density {
            Some(d) => Some(self.positive("particles.density", d, "the areal density in kg/m²")?),
            None => None,
        };
        let mut out = Particles::default();
        match (&p.generate, p.list.is_empty()) {
            (Some(_), false) => return Err(self.err("particles.generate", "both `particles.list` and `particles.generate` are given", "use one of them")),
            (None, true) => return Err(self.err("particles", "no particles: neither `[[particles.list]]` nor `[particles.generate]` is given", "add [particles.generate] with count, radius, seed, region, or [[particles.list]] entries")),
            (None, false) => {
                for (k, q) in p.list.iter().enumerate() {
                    let f = |name: &str| format!("particles.list[{k}].{name}");
                    for (name, v) in [("x", q.x), ("y", q.y), ("vx", q.vx), ("vy", q.vy), ("omega", q.omega)] {
                        if !v.is_finite() {
                            return Err(self.err(&f(name), format!("{name} must be finite, got {}", short(v)), "give a finite number"));
                        }
                    }
                    let a = self.positive(&f("radius"), q.radius, "the radius in metres")?;
                    let m = match (q.mass, density) {
                        (Some(m), _) => self.positive(&f("mass"), m, "the mass in kg")?,
                        (None, Some(rho)) => rho * std::f64::consts::PI * a * a,
                        (None, None) => return Err(self.err(&f("mass"), format!("particle {k} has no mass and `particles.density` is not set"), "set particles.density (kg/m², mass = ρπa²) or give this particle a mass")),
                    };
                    out.push(DVec2::new(q.x, q.y), DVec2::new(q.vx, q.vy), q.omega, a, m);
                }
            }
            (Some(g), true) => {
                let rho = density.ok_or_else(|| self.err("particles.density", "generated particles need `particles.density`", "add density = … (kg/m²) to [particles]; the paper's 1950 disks of 0.02 kg total have ρ ≈ 3.0 kg/m²"))?;
                if g.count == 0 {
                    return Err(self.err("particles.generate.count", "count = 0", "generate at least one particle"));
                }
                // Particles are indexed by u32 in the pair list; a world takes 210–440 B per disk
                // with its contact history (`dem bench`, column B/p, 10⁴–10⁶ disks): 512 B is
                // assumed: a world refused here would not fit, or only just.
                if g.count > u32::MAX as usize {
                    return Err(self.err("particles.generate.count", format!("count = {} is beyond the {} particles a world can index", g.count, u32::MAX), "generate fewer particles"));
                }
                if let Some(available) = available_memory() {
                    let needed = g.count as f64 * 512.0;
                    if needed > available as f64 {
                        return Err(self.err("particles.generate.count", format!("count = {} needs about {:.1} GiB (about 0.5 KiB per disk with its contacts), more than the {:.1} GiB this machine has free", g.count, needed / GIB, available as f64 / GIB), "generate fewer particles, or run on a machine with more memory"));
                    }
                }
                let r0 = self.positive("particles.generate.radius", g.radius[0], "the smallest radius in metres")?;
                let r1 = self.positive("particles.generate.radius", g.radius[1], "the largest radius in metres")?;
                if r0 > r1 {
                    return Err(self.err("particles.generate.radius", format!("radius = [{}, {}] is not [min, max]", short(r0), short(r1)), "write the smaller radius first"));
                }
                let [x0, y0, x1, y1] = g.region;
                if !(x1 > x0 && y1 > y0 && g.region.iter().all(|v| v.is_finite())) {
                    return Err(self.err("particles.generate.region", format!("region {:?} is not [xmin, ymin, xmax, ymax] with xmax > xmin, ymax > ymin", g.region), "give the region as [xmin, ymin, xmax, ymax] in metres"));
                }
                let speed = self.non_negative("particles.generate.speed", g.speed, "the speed in m/s")?;
                let (pos, rad) = generate::random_disks(g.count, r0, r1, DVec2::new(x0, y0), DVec2::new(x1, y1), g.seed).map_err(|placed| {
                    let area = (x1 - x0) * (y1 - y0);
                    let mean_a2 = (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
                    let fraction = g.count as f64 * std::f64::consts::PI * mean_a2 / area;
                    self.err("particles.generate.region", format!("only {placed} of {} particles fit without overlap (the disks would cover {} of the region; random placement stops near 0.5)", g.count, short(fraction)), format!("enlarge the region (to at least {:.3e} m² for an area fraction of 0.4) or generate fewer particles; compress them afterwards with walls", g.count as f64 * std::f64::consts::PI * mean_a2 / 0.4))
                })?;
                let mut rng = generate::Rng::new(g.seed ^ 0xA5A5_A5A5);
                for (x, a) in pos.into_iter().zip(rad) {
                    let phi = rng.range(0.0, std::f64::consts::TAU);
                    let v = speed * DVec2::new(phi.cos(), phi.sin());
                    out.push(x, v, 0.0, a, rho * std::f64::consts::PI * a * a);
                }
            }
        }
        Ok(out)
    }

    /// Every particle's mass, radius, 1/m and 1/I must be normal positive numbers: a density of
    /// 1e-300 or a radius of 1e-300 m had given an infinite 1/I, and `check` had printed NaN.
    pub(super) fn particle_numbers(&self, p: &Particles, spec: &ParticlesSpec) -> Res<()> {
        let normal = |v: f64| v.is_normal() && v > 0.0;
        for i in 0..p.len() {
            let (a, m) = (p.radius[i], p.mass[i]);
            if normal(a) && normal(m) && normal(p.inv_mass[i]) && normal(p.inv_inertia[i]) {
                continue;
            }
            let listed = !spec.list.is_empty();
            let field = match (listed, normal(a)) {
                (true, false) => format!("particles.list[{i}].radius"),
                (true, true) if spec.list[i].mass.is_some() => format!("particles.list[{i}].mass"),
                (false, false) => "particles.generate.radius".into(),
                // A density a user would give, on disks whose mass still degenerates: the radius.
                (false, true) if spec.density.is_some_and(|d| (1e-100..1e100).contains(&d)) => {
                    "particles.generate.radius".into()
                }
                _ => "particles.density".into(),
            };
            let which = [
                ("its radius", a),
                ("its mass", m),
                ("1/m", p.inv_mass[i]),
                ("1/I = 2/(m a²)", p.inv_inertia[i]),
            ]
            .into_iter()
            .find(|(_, v)| !normal(*v))
            .map_or("", |(w, _)| w);
            return Err(self.err(&field, format!("particle {i} (radius {} m): {which} is beyond what a double holds (1e-308 to 1e308)", short(a)), "give the radius in metres and the mass (or density, kg/m²) in SI units, within 1e-100 and 1e100"));
        }
        Ok(())
    }

    pub(super) fn walls(&self, specs: &[WallSpec], law: &ContactLaw) -> Res<Vec<Wall>> {
        let mut walls: Vec<Wall> = Vec::new();
        for (k, w) in specs.iter().enumerate() {
            let f = |name: &str| format!("walls[{k}].{name}");
            if w.name.is_empty()
                || !w
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(self.err(
                    &f("name"),
                    format!(
                        "wall name \"{}\" is empty or has characters other than letters, digits, _",
                        w.name
                    ),
                    "name walls like left, right, bottom, top (the names become CSV columns)",
                ));
            }
            if specs[..k].iter().any(|o| o.name == w.name) {
                return Err(self.err(
                    &f("name"),
                    format!("two walls are named \"{}\"", w.name),
                    "give each wall its own name",
                ));
            }
            let n = DVec2::from(w.normal);
            if !(n.is_finite() && n.length() > 0.0) {
                return Err(self.err(
                    &f("normal"),
                    "the normal is zero or not finite",
                    "give the unit normal pointing into the domain, e.g. [0.0, 1.0] for a floor",
                ));
            }
            let p = DVec2::from(w.point);
            if !p.is_finite() {
                return Err(self.err(
                    &f("point"),
                    "the point is not finite",
                    "give a point of the wall line in metres",
                ));
            }
            let mut wall_law = *law;
            if !w.friction {
                wall_law.friction = None;
            }
            if !w.cohesion {
                wall_law.normal = wall_law.normal.without_cohesion();
            }
            let m = |name: &str| format!("walls[{k}].motion.{name}");
            let control = match &w.motion {
                MotionSpec::Fixed {} => WallControl::Fixed,
                MotionSpec::Velocity { velocity } => {
                    if !velocity.is_finite() {
                        return Err(self.err(
                            &m("velocity"),
                            "velocity must be finite",
                            "give the wall speed in m/s",
                        ));
                    }
                    WallControl::Velocity {
                        velocity: *velocity,
                    }
                }
                MotionSpec::Cosine {
                    travel,
                    period,
                    start,
                } => {
                    if !travel.is_finite() {
                        return Err(self.err(
                            &m("travel"),
                            "travel must be finite",
                            "give the total travel in metres (positive into the domain)",
                        ));
                    }
                    WallControl::Cosine {
                        travel: *travel,
                        period: self.positive(&m("period"), *period, "the period T in seconds")?,
                        start: self.non_negative(
                            &m("start"),
                            *start,
                            "the start time in seconds",
                        )?,
                    }
                }
                MotionSpec::Stress {
                    pressure,
                    mass,
                    damping,
                    length,
                    length_between,
                } => {
                    let length = match (length, length_between) {
                        (Some(l), None) => WallLength::Fixed(self.positive(&m("length"), *l, "the wall length in metres")?),
                        (None, Some([a, b])) => {
                            let find = |name: &String| specs.iter().position(|o| &o.name == name);
                            match (find(a), find(b)) {
                                (Some(ia), Some(ib)) if ia != k && ib != k && ia != ib => {
                                    let (na, nb) = (DVec2::from(specs[ia].normal).normalize(), DVec2::from(specs[ib].normal).normalize());
                                    if na.dot(nb) > -0.999_999 {
                                        return Err(self.err(&m("length_between"), format!("walls \"{a}\" and \"{b}\" are not parallel and facing each other"), "name two opposite walls, e.g. length_between = [\"bottom\", \"top\"]"));
                                    }
                                    WallLength::Between(ia, ib)
                                }
                                _ => return Err(self.err(&m("length_between"), format!("length_between = [\"{a}\", \"{b}\"] must name two other walls of this scenario"), "name two opposite walls, e.g. [\"bottom\", \"top\"]")),
                            }
                        }
                        _ => return Err(self.err(&m("length"), "a stress-controlled wall needs exactly one of `length` (m) and `length_between` (two wall names)", "add length_between = [\"bottom\", \"top\"] (the pressure then acts on the current box height), or length = … in metres")),
                    };
                    WallControl::Stress {
                        pressure: self.non_negative(
                            &m("pressure"),
                            *pressure,
                            "the pressure in N/m",
                        )?,
                        mass: self.positive(&m("mass"), *mass, "the wall mass in kg")?,
                        damping: self.non_negative(
                            &m("damping"),
                            *damping,
                            "the wall damping in kg/s",
                        )?,
                        length,
                    }
                }
            };
            walls.push(Wall::new(&w.name, p, n, wall_law).with_control(control));
        }
        Ok(walls)
    }

    /// The biaxial box: four frictionless, cohesionless walls on the generation region.
    pub(super) fn biaxial_walls(
        &self,
        b: &BiaxialSpec,
        spec: &ScenarioSpec,
        law: &ContactLaw,
    ) -> Res<(Vec<Wall>, BoxWalls)> {
        if !spec.walls.is_empty() {
            return Err(self.err(
                "walls",
                "a [biaxial] scenario makes its own four walls from particles.generate.region",
                "remove the [[walls]] tables",
            ));
        }
        let Some(g) = &spec.particles.generate else {
            return Err(self.err("particles", "a [biaxial] scenario needs [particles.generate]: its region is the initial box", "replace [[particles.list]] by [particles.generate] with count, radius, seed, region"));
        };
        let f = |name: &str| format!("biaxial.{name}");
        self.positive(&f("pressure"), b.pressure, "the side pressure in N/m")?;
        self.positive(&f("period"), b.period, "the cosine period T in seconds")?;
        self.positive(&f("wall_mass"), b.wall_mass, "the wall mass in kg")?;
        self.non_negative(
            &f("wall_damping"),
            b.wall_damping,
            "the wall damping in kg/s",
        )?;
        self.positive(
            &f("relaxed_kinetic_ratio"),
            b.relaxed_kinetic_ratio,
            "the kinetic/elastic energy ratio that counts as relaxed",
        )?;
        self.positive(
            &f("preparation_max_time"),
            b.preparation_max_time,
            "the longest preparation in seconds",
        )?;
        if !(b.final_strain > 0.0 && b.final_strain < 0.5) {
            return Err(self.err(
                &f("final_strain"),
                format!(
                    "final_strain = {} is outside (0, 0.5)",
                    short(b.final_strain)
                ),
                "give the vertical compression at the end as a fraction, e.g. 0.15 for 15 %",
            ));
        }
        let [x0, y0, x1, y1] = g.region;
        let mut wall_law = *law;
        wall_law.friction = None;
        wall_law.normal = wall_law.normal.without_cohesion();
        Ok(box_walls(DVec2::new(x0, y0), DVec2::new(x1, y1), wall_law))
    }
}

const GIB: f64 = (1u64 << 30) as f64;

/// The memory free for a new world, bytes (Linux `/proc/meminfo` `MemAvailable`; None elsewhere).
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}
