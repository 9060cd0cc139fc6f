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
    /// Free text for the reader; checked to be a string, not used.
    #[serde(default, rename = "description")]
    _description: Option<String>,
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
        let gravity = parse_gravity(&cx, spec.gravity_m_s2.as_ref())?;
        if spec.dh.is_empty() {
            return Err(cx.err(0, "dh", "the table has no rows"));
        }
        let table = parse_table(&cx, spec.dh)?;
        if table.joints.is_empty() {
            return Err(cx.err(0, "dh", "the table has no joint rows"));
        }
        let Table { dh, joints, link_specs, pending: tool } = table;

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

/// The gravity vector (m/s^2): the file's `gravity_m_s2`, checked finite, else `-9.81` along z.
fn parse_gravity(cx: &Ctx, g: Option<&Spanned<[f64; 3]>>) -> Result<DVec3, SpecError> {
    match g {
        Some(g) => {
            let v = *g.get_ref();
            if v.iter().any(|x| !x.is_finite()) {
                return Err(cx.err(g.span().start, "gravity_m_s2", "must be finite"));
            }
            Ok(DVec3::from_array(v))
        }
        None => Ok(DVec3::new(0.0, 0.0, -9.81)),
    }
}

/// The table parsed so far: the rows, the joints, each joint's link spec with its row
/// index, and `pending`, the fixed transform since the last joint (the tool at the end).
struct Table {
    dh: Vec<DhRow>,
    joints: Vec<Joint>,
    link_specs: Vec<(usize, Spanned<LinkSpec>)>,
    pending: Pose,
}

/// Walk the DH rows in order: fixed rows fold into the pending transform, joint rows
/// become joints placed at the pending transform times `Rz(theta)`.
fn parse_table(cx: &Ctx, rows: Vec<Spanned<RowSpec>>) -> Result<Table, SpecError> {
    let mut table = Table { dh: Vec::new(), joints: Vec::new(), link_specs: Vec::new(), pending: Pose::IDENTITY };
    for (r, row) in rows.into_iter().enumerate() {
        let row_start = row.span().start;
        let mut row = row.into_inner();
        let (joint, link) = (row.joint.take(), row.link.take());
        let dh = dh_row(cx, r, row)?;
        match joint {
            None => table.push_fixed(cx, r, dh, link.as_ref())?,
            Some(js) => table.push_joint(cx, r, row_start, dh, js, link)?,
        }
    }
    Ok(table)
}

/// Row `r` as a [`DhRow`] without a joint: `a_m`, `alpha_deg`, `d_m` and the optional
/// `theta_deg` (0 when absent) checked finite, angles converted to rad.
fn dh_row(cx: &Ctx, r: usize, row: RowSpec) -> Result<DhRow, SpecError> {
    let f = |name: &str| format!("dh[{r}].{name}");
    let a_m = cx.finite(&row.a_m, &f("a_m"))?;
    let alpha_rad = cx.finite(&row.alpha_deg, &f("alpha_deg"))?.to_radians();
    let d_m = cx.finite(&row.d_m, &f("d_m"))?;
    let theta_rad = match &row.theta_deg {
        Some(t) => cx.finite(t, &f("theta_deg"))?.to_radians(),
        None => 0.0,
    };
    Ok(DhRow { frame: row.frame, a_m, alpha_rad, d_m, theta_rad, joint: None })
}

/// A joint's position limits (rad; unbounded when absent, lower not above upper) and its
/// positive velocity (rad/s) and effort (N m) limits.
fn joint_limit(cx: &Ctx, r: usize, jstart: usize, js: &JointSpec) -> Result<JointLimit, SpecError> {
    let f = |name: &str| format!("dh[{r}].{name}");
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
            format!("lower limit {} deg is above the upper limit {} deg", lower.to_degrees(), upper.to_degrees()),
        ));
    }
    let velocity = cx.positive(&js.velocity_limit_rad_s, &f("joint.velocity_limit_rad_s"))?;
    let effort = cx.positive(&js.effort_limit_nm, &f("joint.effort_limit_nm"))?;
    Ok(JointLimit { lower_rad: lower, upper_rad: upper, velocity_rad_s: velocity, effort_nm: effort })
}

impl Table {
    /// A fixed row (no joint, so no link either): its transform joins the pending one.
    fn push_fixed(&mut self, cx: &Ctx, r: usize, dh: DhRow, link: Option<&Spanned<LinkSpec>>) -> Result<(), SpecError> {
        if let Some(l) = link {
            return Err(cx.err(
                l.span().start,
                format!("dh[{r}].link"),
                "a fixed row (no `joint`) cannot carry a link",
            ));
        }
        self.pending = self.pending.mul(&Pose::dh(dh.a_m, dh.alpha_rad, dh.d_m, dh.theta_rad));
        self.dh.push(dh);
        Ok(())
    }

    /// A joint row (starting at byte `row_start`): limits checked, a unique name and a
    /// link required; the joint sits at the pending transform times `Rz(theta)`, and the
    /// rest of the row starts the next pending transform.
    fn push_joint(
        &mut self,
        cx: &Ctx,
        r: usize,
        row_start: usize,
        mut dh: DhRow,
        js: Spanned<JointSpec>,
        link: Option<Spanned<LinkSpec>>,
    ) -> Result<(), SpecError> {
        let jstart = js.span().start;
        let js = js.into_inner();
        let limit = joint_limit(cx, r, jstart, &js)?;
        if self.joints.iter().any(|j: &Joint| j.name == js.name) {
            let message = format!("joint name `{}` is used twice", js.name);
            return Err(cx.err(jstart, format!("dh[{r}].joint.name"), message));
        }
        let Some(link) = link else {
            return Err(cx.err(
                row_start,
                format!("dh[{r}].link"),
                "a joint row needs a `link` (the body the joint moves)",
            ));
        };
        let placement = self.pending.mul(&Pose::rot_z(dh.theta_rad));
        self.pending = Pose::dh(dh.a_m, dh.alpha_rad, dh.d_m, 0.0);
        dh.joint = Some(self.joints.len());
        self.dh.push(dh);
        self.link_specs.push((r, link));
        self.joints.push(Joint::revolute(js.name, placement, limit));
        Ok(())
    }
}

/// The field name `dh[r].link.<name>` for messages.
fn link_field(r: usize, name: &str) -> String {
    format!("dh[{r}].link.{name}")
}

/// The mass properties of row `r`'s body from its link spec: a square tube, a solid
/// cylinder (both along `seg`, the vector to the next joint origin or the tool, m), or
/// explicit mass, COM and inertia.
fn build_link(cx: &Ctx, r: usize, ls: Spanned<LinkSpec>, seg: DVec3) -> Result<LinkInertia, SpecError> {
    let start = ls.span().start;
    let ls = ls.into_inner();
    let explicit = ls.mass_kg.is_some() || ls.com_m.is_some() || ls.inertia_kg_m2.is_some();
    let kinds = ls.square_tube.is_some() as u8 + ls.solid_cylinder.is_some() as u8 + explicit as u8;
    if kinds != 1 {
        return Err(cx.err(
            start,
            format!("dh[{r}].link"),
            "give exactly one of `square_tube`, `solid_cylinder`, or `mass_kg` + `com_m` + `inertia_kg_m2`",
        ));
    }
    if let Some(t) = ls.square_tube {
        need_segment(cx, r, start, seg, "square_tube")?;
        return tube_link(cx, r, &t.into_inner(), seg);
    }
    if let Some(c) = ls.solid_cylinder {
        need_segment(cx, r, start, seg, "solid_cylinder")?;
        return cylinder_link(cx, r, &c.into_inner(), seg);
    }
    explicit_link(cx, r, start, ls)
}

/// A body shaped along `seg` (m) needs a non-zero length (at least 1e-9 m).
fn need_segment(cx: &Ctx, r: usize, start: usize, seg: DVec3, what: &str) -> Result<(), SpecError> {
    if seg.length() < 1e-9 {
        Err(cx.err(start, link_field(r, what), "the body has zero length (its joint and the next coincide)"))
    } else {
        Ok(())
    }
}

/// A hollow square tube along `seg` (m): sizes checked (inner in `[0, outer)`, an optional
/// `length_m` equal to `|seg|` within 1e-6 m), mass and inertia in closed form.
fn tube_link(cx: &Ctx, r: usize, t: &TubeSpec, seg: DVec3) -> Result<LinkInertia, SpecError> {
    let len = seg.length();
    let outer = cx.positive(&t.outer_m, &link_field(r, "square_tube.outer_m"))?;
    let inner = cx.finite(&t.inner_m, &link_field(r, "square_tube.inner_m"))?;
    if inner < 0.0 || inner >= outer {
        return Err(cx.err(
            t.inner_m.span().start,
            link_field(r, "square_tube.inner_m"),
            format!("must be in [0, outer_m = {outer}), got {inner}"),
        ));
    }
    let rho = cx.positive(&t.density_kg_m3, &link_field(r, "square_tube.density_kg_m3"))?;
    if let Some(l) = &t.length_m {
        let lv = cx.positive(l, &link_field(r, "square_tube.length_m"))?;
        if (lv - len).abs() > 1e-6 {
            return Err(cx.err(
                l.span().start,
                link_field(r, "square_tube.length_m"),
                format!("is {lv} m but the DH table puts the next joint {len:.6} m away"),
            ));
        }
    }
    let (m, ia, it) = square_tube_inertia(outer, inner, len, rho);
    Ok(LinkInertia::axisymmetric(m, seg * 0.5, seg, ia, it))
}

/// A solid cylinder along `seg` (m) of the given radius (m) and mass (kg).
fn cylinder_link(cx: &Ctx, r: usize, c: &CylinderSpec, seg: DVec3) -> Result<LinkInertia, SpecError> {
    let len = seg.length();
    let rad = cx.positive(&c.radius_m, &link_field(r, "solid_cylinder.radius_m"))?;
    let m = cx.positive(&c.mass_kg, &link_field(r, "solid_cylinder.mass_kg"))?;
    let ia = 0.5 * m * rad * rad;
    let it = m * (3.0 * rad * rad + len * len) / 12.0;
    Ok(LinkInertia::axisymmetric(m, seg * 0.5, seg, ia, it))
}

/// Explicit mass properties: all of mass (kg), COM (m) and inertia (kg m^2) required.
fn explicit_link(cx: &Ctx, r: usize, start: usize, ls: LinkSpec) -> Result<LinkInertia, SpecError> {
    let (Some(m), Some(com), Some(inertia)) = (ls.mass_kg, ls.com_m, ls.inertia_kg_m2) else {
        return Err(cx.err(
            start,
            format!("dh[{r}].link"),
            "explicit mass properties need all of `mass_kg`, `com_m`, `inertia_kg_m2`",
        ));
    };
    let mass = cx.positive(&m, &link_field(r, "mass_kg"))?;
    let c = *com.get_ref();
    if c.iter().any(|x| !x.is_finite()) {
        return Err(cx.err(com.span().start, link_field(r, "com_m"), "must be finite"));
    }
    let mat = inertia_matrix(cx, r, &inertia)?;
    Ok(LinkInertia { mass_kg: mass, com_m: DVec3::from_array(c), inertia_kg_m2: mat })
}

/// The explicit inertia tensor (kg m^2, rows as written): finite, symmetric, positive
/// definite and obeying the triangle inequality of principal moments.
fn inertia_matrix(cx: &Ctx, r: usize, inertia: &Spanned<[[f64; 3]; 3]>) -> Result<DMat3, SpecError> {
    let f = |name: &str| link_field(r, name);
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
    Ok(mat)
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
