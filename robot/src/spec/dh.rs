//! TOML robot files: Denavit-Hartenberg tables and their validation.
//!
//! A file is a standard Denavit-Hartenberg table (`T = Rz(theta) Tz(d) Tx(a) Rx(alpha)`)
//! whose rows are either fixed or carry a revolute joint (then `theta_deg` is the
//! joint's offset and the joint variable is added to it), with each joint's limits and
//! the mass properties of the body it moves. Every error names the file, the line and
//! the field. Parsing is pure: callers pass the text and a label for messages.

use super::{ChainInfo, DhRow, RobotSpec, SpecError};
use crate::model::{Chain, Joint, JointLimit, LinkInertia};
use crate::spatial::Pose;
use glam::{DMat3, DVec3};
use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: String,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    gravity_m_s2: Option<Spanned<[f64; 3]>>,
    dh: Vec<Spanned<RowSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RowSpec {
    frame: String,
    a_m: Spanned<f64>,
    alpha_deg: Spanned<f64>,
    d_m: Spanned<f64>,
    #[serde(default)]
    theta_deg: Option<Spanned<f64>>,
    #[serde(default)]
    joint: Option<Spanned<JointSpec>>,
    #[serde(default)]
    link: Option<Spanned<LinkSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointSpec {
    name: String,
    #[serde(default)]
    lower_deg: Option<Spanned<f64>>,
    #[serde(default)]
    upper_deg: Option<Spanned<f64>>,
    velocity_limit_rad_s: Spanned<f64>,
    effort_limit_nm: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinkSpec {
    #[serde(default)]
    square_tube: Option<Spanned<TubeSpec>>,
    #[serde(default)]
    solid_cylinder: Option<Spanned<CylinderSpec>>,
    #[serde(default)]
    mass_kg: Option<Spanned<f64>>,
    #[serde(default)]
    com_m: Option<Spanned<[f64; 3]>>,
    #[serde(default)]
    inertia_kg_m2: Option<Spanned<[[f64; 3]; 3]>>,
}

/// Hollow square tube from this joint's origin to the next joint's (or the tool).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TubeSpec {
    outer_m: Spanned<f64>,
    inner_m: Spanned<f64>,
    density_kg_m3: Spanned<f64>,
    /// Optional check: must equal the distance between the two joint origins.
    #[serde(default)]
    length_m: Option<Spanned<f64>>,
}

/// Solid cylinder from this joint's origin to the next joint's (or the tool).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CylinderSpec {
    radius_m: Spanned<f64>,
    mass_kg: Spanned<f64>,
}

struct Ctx<'a> {
    src: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, offset: usize, field: impl Into<String>, message: impl Into<String>) -> SpecError {
        SpecError::at(self.src, self.file, offset, field, message)
    }

    fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64, SpecError> {
        let x = *v.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(v.span().start, field, format!("must be a finite number, got {x}")))
        }
    }

    fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64, SpecError> {
        let x = self.finite(v, field)?;
        if x > 0.0 { Ok(x) } else { Err(self.err(v.span().start, field, format!("must be positive, got {x}"))) }
    }
}

/// The square tube's mass (kg) and its axial and transverse inertias about the COM
/// (kg m^2), in closed form (ERRATA 7): `m = rho L (a_o^2 - a_i^2)`,
/// `I_axial = rho L (a_o^4 - a_i^4) / 6`, `I_t = rho L ((a_o^4 - a_i^4) + L^2 (a_o^2 - a_i^2)) / 12`.
pub fn square_tube_inertia(outer_m: f64, inner_m: f64, length_m: f64, density_kg_m3: f64) -> (f64, f64, f64) {
    let a2 = outer_m * outer_m - inner_m * inner_m;
    let a4 = outer_m.powi(4) - inner_m.powi(4);
    let rl = density_kg_m3 * length_m;
    (rl * a2, rl * a4 / 6.0, rl * (a4 + length_m * length_m * a2) / 12.0)
}

impl RobotSpec {
    /// Parse and validate a TOML robot file. `file` labels the text in error messages.
    pub fn parse_toml(src: &str, file: &str) -> Result<RobotSpec, SpecError> {
        let cx = Ctx { src, file };
        let spec: FileSpec = toml::from_str(src).map_err(|e| SpecError::from_toml(src, file, &e))?;
        let _ = &spec.description;
        let gravity = match &spec.gravity_m_s2 {
            Some(g) => {
                let v = *g.get_ref();
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(cx.err(g.span().start, "gravity_m_s2", "must be finite"));
                }
                DVec3::from_array(v)
            }
            None => DVec3::new(0.0, 0.0, -9.81),
        };
        if spec.dh.is_empty() {
            return Err(cx.err(0, "dh", "the table has no rows"));
        }

        let mut dh = Vec::new();
        let mut joints = Vec::new();
        let mut link_specs: Vec<(usize, Spanned<LinkSpec>)> = Vec::new();
        let mut pending = Pose::IDENTITY;
        for (r, row) in spec.dh.into_iter().enumerate() {
            let row_start = row.span().start;
            let row = row.into_inner();
            let f = |name: &str| format!("dh[{r}].{name}");
            let a = cx.finite(&row.a_m, &f("a_m"))?;
            let alpha = cx.finite(&row.alpha_deg, &f("alpha_deg"))?.to_radians();
            let d = cx.finite(&row.d_m, &f("d_m"))?;
            let theta = match &row.theta_deg {
                Some(t) => cx.finite(t, &f("theta_deg"))?.to_radians(),
                None => 0.0,
            };
            match row.joint {
                None => {
                    if let Some(l) = &row.link {
                        return Err(cx.err(l.span().start, f("link"), "a fixed row (no `joint`) cannot carry a link"));
                    }
                    pending = pending.mul(&Pose::dh(a, alpha, d, theta));
                    dh.push(DhRow {
                        frame: row.frame,
                        a_m: a,
                        alpha_rad: alpha,
                        d_m: d,
                        theta_rad: theta,
                        joint: None,
                    });
                }
                Some(js) => {
                    let jstart = js.span().start;
                    let js = js.into_inner();
                    let lower = match &js.lower_deg {
                        Some(v) => cx.finite(v, &f("joint.lower_deg"))?.to_radians(),
                        None => f64::NEG_INFINITY,
                    };
                    let upper = match &js.upper_deg {
                        Some(v) => cx.finite(v, &f("joint.upper_deg"))?.to_radians(),
                        None => f64::INFINITY,
                    };
                    if lower > upper {
                        let at = js.lower_deg.as_ref().map_or(jstart, |v| v.span().start);
                        return Err(cx.err(
                            at,
                            f("joint.lower_deg"),
                            format!(
                                "lower limit {} deg is above the upper limit {} deg",
                                lower.to_degrees(),
                                upper.to_degrees()
                            ),
                        ));
                    }
                    let velocity = cx.positive(&js.velocity_limit_rad_s, &f("joint.velocity_limit_rad_s"))?;
                    let effort = cx.positive(&js.effort_limit_nm, &f("joint.effort_limit_nm"))?;
                    if joints.iter().any(|j: &Joint| j.name == js.name) {
                        return Err(cx.err(jstart, f("joint.name"), format!("joint name `{}` is used twice", js.name)));
                    }
                    let Some(link) = row.link else {
                        return Err(cx.err(
                            row_start,
                            f("link"),
                            "a joint row needs a `link` (the body the joint moves)",
                        ));
                    };
                    let placement = pending.mul(&Pose::rot_z(theta));
                    pending = Pose::dh(a, alpha, d, 0.0);
                    dh.push(DhRow {
                        frame: row.frame,
                        a_m: a,
                        alpha_rad: alpha,
                        d_m: d,
                        theta_rad: theta,
                        joint: Some(joints.len()),
                    });
                    link_specs.push((r, link));
                    let limit =
                        JointLimit { lower_rad: lower, upper_rad: upper, velocity_rad_s: velocity, effort_nm: effort };
                    joints.push(Joint::revolute(js.name, placement, limit));
                }
            }
        }
        if joints.is_empty() {
            return Err(cx.err(0, "dh", "the table has no joint rows"));
        }
        let tool = pending;

        // Each body spans from its joint origin to the next joint origin (or the tool),
        // expressed in its own frame.
        let mut links = Vec::with_capacity(joints.len());
        for (i, (r, ls)) in link_specs.into_iter().enumerate() {
            let seg = if i + 1 < joints.len() { joints[i + 1].placement.pos } else { tool.pos };
            links.push(build_link(&cx, r, ls, seg)?);
        }
        let info = ChainInfo::of_dh(&joints, &links);
        Ok(RobotSpec { chain: Chain { name: spec.name, joints, links, tool, gravity }, dh, info })
    }
}

fn build_link(cx: &Ctx, r: usize, ls: Spanned<LinkSpec>, seg: DVec3) -> Result<LinkInertia, SpecError> {
    let start = ls.span().start;
    let ls = ls.into_inner();
    let f = |name: &str| format!("dh[{r}].link.{name}");
    let explicit = ls.mass_kg.is_some() || ls.com_m.is_some() || ls.inertia_kg_m2.is_some();
    let kinds = ls.square_tube.is_some() as u8 + ls.solid_cylinder.is_some() as u8 + explicit as u8;
    if kinds != 1 {
        return Err(cx.err(
            start,
            format!("dh[{r}].link"),
            "give exactly one of `square_tube`, `solid_cylinder`, or `mass_kg` + `com_m` + `inertia_kg_m2`",
        ));
    }
    let len = seg.length();
    let need_segment = |what: &str| {
        if len < 1e-9 {
            Err(cx.err(
                start,
                format!("dh[{r}].link.{what}"),
                "the body has zero length (its joint and the next coincide)",
            ))
        } else {
            Ok(())
        }
    };
    if let Some(t) = ls.square_tube {
        need_segment("square_tube")?;
        let t = t.into_inner();
        let outer = cx.positive(&t.outer_m, &f("square_tube.outer_m"))?;
        let inner = cx.finite(&t.inner_m, &f("square_tube.inner_m"))?;
        if inner < 0.0 || inner >= outer {
            return Err(cx.err(
                t.inner_m.span().start,
                f("square_tube.inner_m"),
                format!("must be in [0, outer_m = {outer}), got {inner}"),
            ));
        }
        let rho = cx.positive(&t.density_kg_m3, &f("square_tube.density_kg_m3"))?;
        if let Some(l) = &t.length_m {
            let lv = cx.positive(l, &f("square_tube.length_m"))?;
            if (lv - len).abs() > 1e-6 {
                return Err(cx.err(
                    l.span().start,
                    f("square_tube.length_m"),
                    format!("is {lv} m but the DH table puts the next joint {len:.6} m away"),
                ));
            }
        }
        let (m, ia, it) = square_tube_inertia(outer, inner, len, rho);
        return Ok(LinkInertia::axisymmetric(m, seg * 0.5, seg, ia, it));
    }
    if let Some(c) = ls.solid_cylinder {
        need_segment("solid_cylinder")?;
        let c = c.into_inner();
        let rad = cx.positive(&c.radius_m, &f("solid_cylinder.radius_m"))?;
        let m = cx.positive(&c.mass_kg, &f("solid_cylinder.mass_kg"))?;
        let ia = 0.5 * m * rad * rad;
        let it = m * (3.0 * rad * rad + len * len) / 12.0;
        return Ok(LinkInertia::axisymmetric(m, seg * 0.5, seg, ia, it));
    }
    let (Some(m), Some(com), Some(inertia)) = (ls.mass_kg, ls.com_m, ls.inertia_kg_m2) else {
        return Err(cx.err(
            start,
            format!("dh[{r}].link"),
            "explicit mass properties need all of `mass_kg`, `com_m`, `inertia_kg_m2`",
        ));
    };
    let mass = cx.positive(&m, &f("mass_kg"))?;
    let c = *com.get_ref();
    if c.iter().any(|x| !x.is_finite()) {
        return Err(cx.err(com.span().start, f("com_m"), "must be finite"));
    }
    let i = *inertia.get_ref();
    let at = inertia.span().start;
    if i.iter().flatten().any(|x| !x.is_finite()) {
        return Err(cx.err(at, f("inertia_kg_m2"), "must be finite"));
    }
    #[allow(clippy::needless_range_loop)]
    for a in 0..3 {
        for b in 0..3 {
            if !i[a][b].is_finite() {
                return Err(cx.err(at, f("inertia_kg_m2"), "must be finite"));
            }
            if (i[a][b] - i[b][a]).abs() > 1e-12 * (1.0 + i[a][b].abs()) {
                return Err(cx.err(
                    at,
                    f("inertia_kg_m2"),
                    format!("is not symmetric: [{a}][{b}] = {} but [{b}][{a}] = {}", i[a][b], i[b][a]),
                ));
            }
        }
    }
    let mat = DMat3::from_cols_array_2d(&i).transpose();
    // Positive definite (Sylvester) and the triangle inequality of principal moments.
    let m1 = mat.x_axis.x;
    let m2 = mat.x_axis.x * mat.y_axis.y - mat.y_axis.x * mat.x_axis.y;
    let m3 = mat.determinant();
    if !(m1 > 0.0 && m2 > 0.0 && m3 > 0.0) {
        return Err(cx.err(at, f("inertia_kg_m2"), "is not positive definite"));
    }
    let (ixx, iyy, izz) = (mat.x_axis.x, mat.y_axis.y, mat.z_axis.z);
    if ixx + iyy < izz * (1.0 - 1e-9) || iyy + izz < ixx * (1.0 - 1e-9) || izz + ixx < iyy * (1.0 - 1e-9) {
        return Err(cx.err(at, f("inertia_kg_m2"), "violates the triangle inequality (no physical body has it)"));
    }
    Ok(LinkInertia { mass_kg: mass, com_m: DVec3::from_array(c), inertia_kg_m2: mat })
}

/// Pull a field name out of toml's messages such as "unknown field `foo`" or "missing field `bar`".
pub(super) fn field_from_toml_message(msg: &str) -> String {
    for key in ["unknown field `", "missing field `", "duplicate key `"] {
        if let Some(p) = msg.find(key) {
            let rest = &msg[p + key.len()..];
            if let Some(e) = rest.find('`') {
                return rest[..e].to_string();
            }
        }
    }
    "(syntax)".to_string()
}
