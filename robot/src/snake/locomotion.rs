//! Planar snake locomotion with anisotropic viscous ground friction, after Liljeback et al.,
//! *Snake Robots* (Springer 2013), ch. 2.
//!
//! # Model
//!
//! `N` identical links of mass `m`, length `2l` and inertia `J` about their centre (a thin
//! rod, `J = m l^2 / 3`, in [`SnakeParams::liljeback`]; a robot file's snake through
//! [`SnakeParams::from_model`], see [`crate::snake::ground`] for how its pitch and yaw
//! joints map onto this model), joined by `N - 1` revolute yaw joints, lie on flat ground.
//! Generalised coordinates: absolute link angles `theta` (rad, from the world x axis) and
//! the centre of mass `p` (m). With `u_i = (cos theta_i, sin theta_i)`,
//! `n_i = (-sin theta_i, cos theta_i)`, the joint constraints
//! `r_{i+1} = r_i + l (u_i + u_{i+1})` and `p = mean(r_i)` give every link centre as
//! `r_i = p + l sum_j a_ij u_j`, with a constant matrix `a` whose columns sum to zero.
//! Hence `r_i_dot = p_dot + l sum_j a_ij theta_j_dot n_j` and the kinetic energy splits,
//! `T = 1/2 N m |p_dot|^2 + 1/2 theta_dot^T M(theta) theta_dot`, with
//! `M_jk = m G_jk cos(theta_j - theta_k) + J delta_jk`, `G = l^2 a^T a`. Lagrange's
//! equations (the joint constraint forces do no work and drop out) are
//!
//! ```text
//! M(theta) theta_ddot + W(theta) theta_dot^2 = Q_theta + D^T tau
//!     W_jk = m G_jk sin(theta_j - theta_k)
//!     (Q_theta)_j = l sum_i a_ij (f_i . n_j)
//! N m p_ddot = sum_i f_i
//! ```
//!
//! which is Liljeback's model (his `V = A^T (D D^T)^-1 A` is our `a^T a`). `D` is the
//! `(N-1) x N` difference matrix: joint `k` has angle `phi_k = theta_k - theta_{k+1}` and its
//! torque `tau_k` acts `+tau_k` on link `k` and `-tau_k` on link `k + 1`. Viscous friction on
//! link `i`, at its centre, from its velocity in link axes:
//! `f_i = -c_t (v_i . u_i) u_i - c_n (v_i . n_i) n_i` (N); friction torques about the link
//! centres are neglected, as in Liljeback's ch. 2 model.
//!
//! With isotropic friction (`c_n = c_t = c`) the total force is `-c sum_i v_i = -c N p_dot`
//! (the shape velocities sum to zero), so a snake starting at rest never moves its centre
//! of mass whatever its joints do; anisotropy (`c_n > c_t`) is what propels it.
//!
//! Joint torques come from a PD controller on the joint angles,
//! `tau_k = k_p (phi_ref_k - phi_k) + k_d (phi_ref_dot_k - phi_dot_k)`, saturated at
//! `max_torque_nm`, towards a [`Gait`] reference (normally the serpenoid time form
//! [`crate::snake::gaits::Serpenoid::time_form`] with offset `gamma` for steering) clamped to
//! `+/- joint_limit_rad`. Integration: classic fixed-step RK4 (the PD torque is evaluated
//! at every stage). All buffers are allocated in [`SnakeSim::new`]; `step` does not allocate.
//!
//! # Directions (measured, see the tests)
//!
//! With `phi_k = A sin(omega t + k beta)`, `beta > 0`, the body wave travels from link
//! `N - 1` towards link 0 and the snake moves towards link `N - 1` (its head): from a start
//! along +x with link `N - 1` at the +x end, the CM moves along +x. A positive offset
//! `gamma` bends the body so that `theta_k > theta_{k+1}` on average and the heading
//! (mean link angle) turns clockwise (decreases).

use super::gaits::{ClampStats, Gait, GaitError};
use glam::DVec2;

/// Why a snake simulation could not be built or stepped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LocomotionError {
    /// The snake needs at least two links (one joint).
    #[error("a snake needs at least 2 links (got {0})")]
    TooFewLinks(usize),
    /// A parameter is NaN/infinite or outside its valid range.
    #[error("invalid snake parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// The gait drives a different number of joints than the snake has.
    #[error("gait drives {gait} joints but the snake has {joints}")]
    GaitDof {
        /// Joints the gait drives.
        gait: usize,
        /// Joints of the snake (`links - 1`).
        joints: usize,
    },
    /// The state became NaN/infinite (step too large for the gains).
    #[error("simulation diverged at t = {t_s} s (step too large?)")]
    Diverged {
        /// Time of divergence (s).
        t_s: f64,
    },
    /// A gait error.
    #[error(transparent)]
    Gait(#[from] GaitError),
}

fn check(name: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<f64, LocomotionError> {
    if value.is_finite() && ok { Ok(value) } else { Err(LocomotionError::InvalidParameter { name, value, reason }) }
}

/// Physical and controller parameters of the planar snake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SnakeParams {
    /// Number of links `N` (>= 2).
    pub links: usize,
    /// Half link length `l` (m).
    pub half_length_m: f64,
    /// Link mass `m` (kg).
    pub mass_kg: f64,
    /// Link inertia about its centre `J` (kg m^2), about the axis normal to the ground;
    /// [`SnakeParams::liljeback`] uses `m l^2 / 3`, [`SnakeParams::from_model`] the robot's.
    pub inertia_kg_m2: f64,
    /// Tangential viscous friction coefficient `c_t` (N s/m), along the link.
    pub c_t: f64,
    /// Normal viscous friction coefficient `c_n` (N s/m), across the link.
    pub c_n: f64,
    /// Joint PD stiffness `k_p` (N m/rad).
    pub kp: f64,
    /// Joint PD damping `k_d` (N m s/rad).
    pub kd: f64,
    /// Joint torque saturation (N m); `f64::INFINITY` for none.
    pub max_torque_nm: f64,
    /// Joint reference limit (rad): references are clamped to `+/-` this and counted.
    pub joint_limit_rad: f64,
}

impl SnakeParams {
    /// Liljeback's example snake: 10 links, `l = 0.07 m`, `m = 1 kg`, `J = m l^2/3`,
    /// `c_t = 1`, `c_n = 10 N s/m`, `k_p = 20 N m/rad`, `k_d = 5 N m s/rad`, no torque
    /// saturation, joint limit `pi/2`.
    pub fn liljeback() -> Self {
        let (l, m) = (0.07, 1.0);
        SnakeParams {
            links: 10,
            half_length_m: l,
            mass_kg: m,
            inertia_kg_m2: m * l * l / 3.0,
            c_t: 1.0,
            c_n: 10.0,
            kp: 20.0,
            kd: 5.0,
            max_torque_nm: f64::INFINITY,
            joint_limit_rad: std::f64::consts::FRAC_PI_2,
        }
    }

    /// Rough largest stable RK4 step (s): the PD damping makes the equations stiff, with
    /// a fastest decay rate of about `4 k_d / J` (alternating joint mode), and RK4 is stable
    /// for `dt |lambda| < 2.78`. Liljeback's numbers give about 0.2 ms; the tests use 0.2 ms
    /// and agree with 0.1 ms and 0.05 ms to 1e-10 m.
    pub fn stable_step_s(&self) -> f64 {
        let damping = 4.0 * self.kd / self.inertia_kg_m2;
        let stiffness = (4.0 * self.kp / self.inertia_kg_m2).sqrt();
        let friction = 4.0 * self.c_n.max(self.c_t) / self.mass_kg;
        2.5 / damping.max(stiffness).max(friction).max(1e-12)
    }

    /// Body length `2 l N` (m).
    pub fn body_length_m(&self) -> f64 {
        2.0 * self.half_length_m * self.links as f64
    }

    pub(crate) fn validate(&self) -> Result<(), LocomotionError> {
        if self.links < 2 {
            return Err(LocomotionError::TooFewLinks(self.links));
        }
        check("half_length_m", self.half_length_m, self.half_length_m > 0.0, "must be > 0")?;
        check("mass_kg", self.mass_kg, self.mass_kg > 0.0, "must be > 0")?;
        check("inertia_kg_m2", self.inertia_kg_m2, self.inertia_kg_m2 > 0.0, "must be > 0")?;
        check("c_t", self.c_t, self.c_t >= 0.0, "must be >= 0")?;
        check("c_n", self.c_n, self.c_n >= 0.0, "must be >= 0")?;
        check("kp", self.kp, self.kp >= 0.0, "must be >= 0")?;
        check("kd", self.kd, self.kd >= 0.0, "must be >= 0")?;
        if self.max_torque_nm.is_nan() || self.max_torque_nm <= 0.0 {
            return Err(LocomotionError::InvalidParameter {
                name: "max_torque_nm",
                value: self.max_torque_nm,
                reason: "must be > 0 (may be infinite)",
            });
        }
        check("joint_limit_rad", self.joint_limit_rad, self.joint_limit_rad > 0.0, "must be > 0")?;
        Ok(())
    }
}

impl Default for SnakeParams {
    fn default() -> Self {
        Self::liljeback()
    }
}

/// Preallocated buffers of the right-hand side.
#[derive(Clone, Debug)]
struct Work {
    /// Link unit vectors.
    u: Vec<DVec2>,
    /// Link normals.
    nrm: Vec<DVec2>,
    /// Link centre velocities (m/s).
    v: Vec<DVec2>,
    /// Friction forces (N).
    f: Vec<DVec2>,
    /// Joint torques (N m).
    tau: Vec<f64>,
    /// Mass matrix, then its Cholesky factor (row-major N x N).
    m: Vec<f64>,
    /// Right-hand side, then the solution.
    rhs: Vec<f64>,
}

/// The planar snake simulator; see the module docs for the equations.
pub struct SnakeSim {
    params: SnakeParams,
    /// `a` (row-major N x N, dimensionless; multiply by `l`).
    a: Vec<f64>,
    /// `G = l^2 a^T a` (m^2, row-major N x N).
    g: Vec<f64>,
    /// State `[theta (N), p (2), theta_dot (N), p_dot (2)]`.
    x: Vec<f64>,
    t_s: f64,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    work: Work,
    gait: Option<Box<dyn Gait + Send + Sync>>,
    clamps: ClampStats,
}

impl SnakeSim {
    /// A straight snake along +x (all `theta = 0`, link `N - 1` at the +x end), CM at the
    /// origin, at rest, with zero joint torques until [`SnakeSim::set_gait`].
    pub fn new(params: SnakeParams) -> Result<Self, LocomotionError> {
        params.validate()?;
        let n = params.links;
        let l = params.half_length_m;
        // b_ij: coefficient of u_j in (r_i - r_0) / l.
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = f64::from(u8::from(j < i)) + f64::from(u8::from(j >= 1 && j <= i));
            }
        }
        for j in 0..n {
            let mean = (0..n).map(|i| a[i * n + j]).sum::<f64>() / n as f64;
            for i in 0..n {
                a[i * n + j] -= mean;
            }
        }
        let mut g = vec![0.0; n * n];
        for j in 0..n {
            for k in 0..n {
                g[j * n + k] = l * l * (0..n).map(|i| a[i * n + j] * a[i * n + k]).sum::<f64>();
            }
        }
        let dim = 2 * (n + 2);
        Ok(SnakeSim {
            params,
            a,
            g,
            x: vec![0.0; dim],
            t_s: 0.0,
            k: [vec![0.0; dim], vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]],
            tmp: vec![0.0; dim],
            work: Work {
                u: vec![DVec2::X; n],
                nrm: vec![DVec2::Y; n],
                v: vec![DVec2::ZERO; n],
                f: vec![DVec2::ZERO; n],
                tau: vec![0.0; n - 1],
                m: vec![0.0; n * n],
                rhs: vec![0.0; n],
            },
            gait: None,
            clamps: ClampStats::default(),
        })
    }

    /// Drive the joints with a PD controller towards `gait` (which must have `links - 1` joints).
    pub fn set_gait(&mut self, gait: impl Gait + Send + Sync + 'static) -> Result<(), LocomotionError> {
        let joints = self.params.links - 1;
        if gait.dof() != joints {
            return Err(LocomotionError::GaitDof { gait: gait.dof(), joints });
        }
        self.gait = Some(Box::new(gait));
        Ok(())
    }

    /// Remove the gait: zero joint torques from now on.
    pub fn clear_gait(&mut self) {
        self.gait = None;
    }

    /// Set the body shape: joint angles `phi` (rad) and rates (rad/s), both of length
    /// `links - 1`, mean link angle `heading_rad` with zero mean rate. CM position and
    /// velocity are kept.
    #[allow(clippy::needless_range_loop)]
    pub fn set_shape(&mut self, phi: &[f64], phi_dot: &[f64], heading_rad: f64) -> Result<(), LocomotionError> {
        let n = self.params.links;
        if phi.len() != n - 1 || phi_dot.len() != n - 1 {
            return Err(LocomotionError::GaitDof { gait: phi.len().min(phi_dot.len()), joints: n - 1 });
        }
        check("heading_rad", heading_rad, true, "must be finite")?;
        for (&p, &pd) in phi.iter().zip(phi_dot) {
            check("phi", p, true, "must be finite")?;
            check("phi_dot", pd, true, "must be finite")?;
        }
        for (offset, src, shift) in [(0, phi, heading_rad), (n + 2, phi_dot, 0.0)] {
            // theta_{k+1} = theta_k - phi_k, then shift to the requested mean.
            self.x[offset] = 0.0;
            for k in 0..n - 1 {
                self.x[offset + k + 1] = self.x[offset + k] - src[k];
            }
            let mean = self.x[offset..offset + n].iter().sum::<f64>() / n as f64;
            for v in &mut self.x[offset..offset + n] {
                *v += shift - mean;
            }
        }
        Ok(())
    }

    /// Set the CM velocity (m/s).
    pub fn set_cm_velocity(&mut self, v_m_s: DVec2) {
        let n = self.params.links;
        self.x[2 * n + 2] = v_m_s.x;
        self.x[2 * n + 3] = v_m_s.y;
    }

    /// The parameters.
    pub fn params(&self) -> &SnakeParams {
        &self.params
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Absolute link angles (rad).
    pub fn link_angles_rad(&self) -> &[f64] {
        &self.x[..self.params.links]
    }

    /// Absolute link rates (rad/s).
    pub fn link_rates_rad_s(&self) -> &[f64] {
        let n = self.params.links;
        &self.x[n + 2..2 * n + 2]
    }

    /// Joint angle `phi_k = theta_k - theta_{k+1}` (rad); `None` unless `k < links - 1`.
    pub fn joint_angle_rad(&self, k: usize) -> Option<f64> {
        (k + 1 < self.params.links).then(|| self.x[k] - self.x[k + 1])
    }

    /// CM position (m).
    pub fn cm_position_m(&self) -> DVec2 {
        let n = self.params.links;
        DVec2::new(self.x[n], self.x[n + 1])
    }

    /// CM velocity (m/s).
    pub fn cm_velocity_m_s(&self) -> DVec2 {
        let n = self.params.links;
        DVec2::new(self.x[2 * n + 2], self.x[2 * n + 3])
    }

    /// Heading: the mean link angle (rad).
    pub fn heading_rad(&self) -> f64 {
        self.link_angles_rad().iter().sum::<f64>() / self.params.links as f64
    }

    /// Forward velocity: CM velocity along the heading (m/s).
    pub fn forward_velocity_m_s(&self) -> f64 {
        let h = self.heading_rad();
        self.cm_velocity_m_s().dot(DVec2::new(h.cos(), h.sin()))
    }

    /// Centre of link `i` (m); `None` unless `i < links`.
    pub fn link_position_m(&self, i: usize) -> Option<DVec2> {
        (i < self.params.links).then(|| self.link_pos(i))
    }

    fn link_pos(&self, i: usize) -> DVec2 {
        let n = self.params.links;
        let l = self.params.half_length_m;
        let mut r = self.cm_position_m();
        for j in 0..n {
            let (s, c) = self.x[j].sin_cos();
            r += DVec2::new(c, s) * (l * self.a[i * n + j]);
        }
        r
    }

    /// Centres of all links (m), written into `out` (length `links`); no allocation.
    pub fn link_positions_m(&self, out: &mut [DVec2]) {
        for (i, o) in out.iter_mut().enumerate().take(self.params.links) {
            *o = self.link_pos(i);
        }
    }

    /// Velocity of the centre of link `i` (m/s); `None` unless `i < links`.
    pub fn link_velocity_m_s(&self, i: usize) -> Option<DVec2> {
        (i < self.params.links).then(|| self.link_vel(i))
    }

    fn link_vel(&self, i: usize) -> DVec2 {
        let n = self.params.links;
        let l = self.params.half_length_m;
        let mut v = self.cm_velocity_m_s();
        for j in 0..n {
            let (s, c) = self.x[j].sin_cos();
            v += DVec2::new(-s, c) * (l * self.a[i * n + j] * self.x[n + 2 + j]);
        }
        v
    }

    /// Kinetic energy `sum_i (m |v_i|^2 + J theta_dot_i^2) / 2` (J), from the link velocities.
    pub fn kinetic_energy_j(&self) -> f64 {
        let p = &self.params;
        let rates = self.link_rates_rad_s();
        (0..p.links)
            .map(|i| 0.5 * p.mass_kg * self.link_vel(i).length_squared() + 0.5 * p.inertia_kg_m2 * rates[i] * rates[i])
            .sum()
    }

    /// Angular momentum about the CM, `sum_i m (r_i - p) x v_i + J theta_dot_i` (kg m^2/s).
    pub fn angular_momentum_kg_m2_s(&self) -> f64 {
        let p = &self.params;
        let cm = self.cm_position_m();
        let rates = self.link_rates_rad_s();
        (0..p.links)
            .map(|i| p.mass_kg * (self.link_pos(i) - cm).perp_dot(self.link_vel(i)) + p.inertia_kg_m2 * rates[i])
            .sum()
    }

    /// Clamp counts of the gait references (one sample per step).
    pub fn clamp_stats(&self) -> ClampStats {
        self.clamps
    }

    /// Advance by `dt_s` (s) with one RK4 step.
    pub fn step(&mut self, dt_s: f64) -> Result<(), LocomotionError> {
        check("dt_s", dt_s, dt_s > 0.0, "must be > 0")?;
        let t = self.t_s;
        let mut clamped = 0;
        let [k1, k2, k3, k4] = &mut self.k;
        let gait = self.gait.as_deref();
        clamped += rhs(&self.params, &self.a, &self.g, gait, &mut self.work, t, &self.x, k1);
        lincomb(&mut self.tmp, &self.x, 0.5 * dt_s, k1);
        rhs(&self.params, &self.a, &self.g, gait, &mut self.work, t + 0.5 * dt_s, &self.tmp, k2);
        lincomb(&mut self.tmp, &self.x, 0.5 * dt_s, k2);
        rhs(&self.params, &self.a, &self.g, gait, &mut self.work, t + 0.5 * dt_s, &self.tmp, k3);
        lincomb(&mut self.tmp, &self.x, dt_s, k3);
        rhs(&self.params, &self.a, &self.g, gait, &mut self.work, t + dt_s, &self.tmp, k4);
        for (i, x) in self.x.iter_mut().enumerate() {
            *x += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        self.t_s = t + dt_s;
        if self.gait.is_some() {
            self.clamps.record(clamped);
        }
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(LocomotionError::Diverged { t_s: self.t_s });
        }
        Ok(())
    }
}

/// `out = x + h k`.
fn lincomb(out: &mut [f64], x: &[f64], h: f64, k: &[f64]) {
    for ((o, &xi), &ki) in out.iter_mut().zip(x).zip(k) {
        *o = xi + h * ki;
    }
}

/// State derivative of `x` at `t` into `out`; returns how many joint references were clamped.
// Index loops mirror the matrix formulas of the module docs.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn rhs(
    p: &SnakeParams,
    a: &[f64],
    g: &[f64],
    gait: Option<&(dyn Gait + Send + Sync)>,
    w: &mut Work,
    t: f64,
    x: &[f64],
    out: &mut [f64],
) -> usize {
    let n = p.links;
    let (theta, rest) = x.split_at(n);
    let pd = DVec2::new(rest[n + 2], rest[n + 3]);
    let theta_dot = &rest[2..n + 2];
    for j in 0..n {
        let (s, c) = theta[j].sin_cos();
        w.u[j] = DVec2::new(c, s);
        w.nrm[j] = DVec2::new(-s, c);
    }
    let f_sum = friction_forces(p, a, pd, theta_dot, w);
    let clamped = joint_torques(p, gait, t, theta, theta_dot, &mut w.tau);
    mass_system(p, a, g, theta, theta_dot, w);
    cholesky_solve(n, &mut w.m, &mut w.rhs);
    out[..n].copy_from_slice(theta_dot);
    out[n] = pd.x;
    out[n + 1] = pd.y;
    out[n + 2..2 * n + 2].copy_from_slice(&w.rhs);
    let pdd = f_sum / (n as f64 * p.mass_kg);
    out[2 * n + 2] = pdd.x;
    out[2 * n + 3] = pdd.y;
    clamped
}

/// Link centre velocities `w.v` (m/s) from the CM velocity `pd` (m/s) and the link rates
/// (rad/s), and the anisotropic viscous friction on each link `w.f` (N); returns their
/// sum (N). Needs the link frames `w.u`, `w.nrm`.
#[allow(clippy::needless_range_loop)]
fn friction_forces(p: &SnakeParams, a: &[f64], pd: DVec2, theta_dot: &[f64], w: &mut Work) -> DVec2 {
    let n = p.links;
    let l = p.half_length_m;
    let mut f_sum = DVec2::ZERO;
    for i in 0..n {
        let mut v = pd;
        for j in 0..n {
            v += w.nrm[j] * (l * a[i * n + j] * theta_dot[j]);
        }
        w.v[i] = v;
        let f = -w.u[i] * (p.c_t * v.dot(w.u[i])) - w.nrm[i] * (p.c_n * v.dot(w.nrm[i]));
        w.f[i] = f;
        f_sum += f;
    }
    f_sum
}

/// Joint torques `tau` (N m) at `t` (s): PD towards the gait's references (clamped to the
/// joint limit, rad), saturated at the torque limit; zero without a gait. Returns how
/// many references were clamped.
fn joint_torques(
    p: &SnakeParams,
    gait: Option<&(dyn Gait + Send + Sync)>,
    t: f64,
    theta: &[f64],
    theta_dot: &[f64],
    tau: &mut [f64],
) -> usize {
    let mut clamped = 0;
    for k in 0..p.links - 1 {
        tau[k] = match gait {
            Some(gait) => {
                let (mut r, mut rd) = gait.joint(k, t);
                if r.abs() > p.joint_limit_rad || r.is_nan() {
                    r = if r.is_nan() { 0.0 } else { r.clamp(-p.joint_limit_rad, p.joint_limit_rad) };
                    rd = 0.0;
                    clamped += 1;
                }
                let phi = theta[k] - theta[k + 1];
                let phi_dot = theta_dot[k] - theta_dot[k + 1];
                (p.kp * (r - phi) + p.kd * (rd - phi_dot)).clamp(-p.max_torque_nm, p.max_torque_nm)
            }
            None => 0.0,
        };
    }
    clamped
}

/// The mass matrix `w.m` (kg m^2) and right-hand side `w.rhs` (N m) of the link
/// accelerations, from the friction forces `w.f`, the joint torques `w.tau` and the
/// centripetal terms of the link rates (rad/s).
#[allow(clippy::needless_range_loop)]
fn mass_system(p: &SnakeParams, a: &[f64], g: &[f64], theta: &[f64], theta_dot: &[f64], w: &mut Work) {
    let n = p.links;
    let l = p.half_length_m;
    for j in 0..n {
        let mut q = 0.0;
        for i in 0..n {
            q += a[i * n + j] * w.f[i].dot(w.nrm[j]);
        }
        q *= l;
        if j < n - 1 {
            q += w.tau[j];
        }
        if j >= 1 {
            q -= w.tau[j - 1];
        }
        for k in 0..n {
            let gjk = p.mass_kg * g[j * n + k];
            let d = theta[j] - theta[k];
            let (s, c) = d.sin_cos();
            w.m[j * n + k] = gjk * c + if j == k { p.inertia_kg_m2 } else { 0.0 };
            q -= gjk * s * theta_dot[k] * theta_dot[k];
        }
        w.rhs[j] = q;
    }
}

/// Solve `M x = b` in place (`M` SPD, row-major `n x n`, overwritten by its Cholesky factor;
/// `b` overwritten by `x`). `M` is SPD here because `J > 0`; a non-positive pivot (never
/// expected) is floored so that the result stays finite.
fn cholesky_solve(n: usize, m: &mut [f64], b: &mut [f64]) {
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        let d = d.max(1e-300).sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= m[i * n + k] * b[k];
        }
        b[i] = s / m[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= m[k * n + i] * b[k];
        }
        b[i] = s / m[i * n + i];
    }
}

/// One CM sample of a [`Trajectory`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CmSample {
    /// Time (s).
    pub t_s: f64,
    /// CM position (m).
    pub cm_m: DVec2,
    /// Heading, the mean link angle (rad).
    pub heading_rad: f64,
}

/// The body at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct BodySnapshot {
    /// Time (s).
    pub t_s: f64,
    /// Link centres (m).
    pub link_centres_m: Vec<DVec2>,
    /// Absolute link angles (rad); link `i` spans `centre +/- l (cos, sin)(angle)`.
    pub link_angles_rad: Vec<f64>,
}

/// Result of [`simulate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// CM samples at about 100 Hz (every `max(1, round(0.01 s / dt))` steps), first at `t = 0`.
    pub cm_path: Vec<CmSample>,
    /// Body snapshots at the first step at or after each requested instant.
    pub snapshots: Vec<BodySnapshot>,
    /// Time average of the forward velocity (CM velocity along the heading) (m/s).
    pub average_forward_speed_m_s: f64,
    /// CM displacement from start to end (m).
    pub net_displacement_m: DVec2,
    /// Heading change from start to end (rad).
    pub heading_change_rad: f64,
    /// Clamp counts of the joint references.
    pub clamps: ClampStats,
}

/// Simulate a snake with `params` driven by `gait` for `duration_s` (s) at step `dt_s` (s).
///
/// Starts straight along +x with the CM at the origin at rest, then sets the shape to the
/// (clamped) gait at `t = 0` so that the PD controller starts on its reference.
/// `snapshot_times_s` (s) are the instants of the body snapshots. `dt_s` should not exceed
/// [`SnakeParams::stable_step_s`]; a diverging run returns [`LocomotionError::Diverged`].
pub fn simulate(
    params: &SnakeParams,
    gait: impl Gait + Send + Sync + 'static,
    duration_s: f64,
    dt_s: f64,
    snapshot_times_s: &[f64],
) -> Result<Trajectory, LocomotionError> {
    check("duration_s", duration_s, duration_s >= 0.0, "must be >= 0")?;
    check("dt_s", dt_s, dt_s > 0.0, "must be > 0")?;
    let steps_f = (duration_s / dt_s).round();
    check("dt_s", dt_s, steps_f <= 1e8, "more than 1e8 steps")?;
    let steps = steps_f as usize;
    let mut sim = SnakeSim::new(*params)?;
    let joints = params.links - 1;
    let mut phi = vec![0.0; joints];
    let mut phi_dot = vec![0.0; joints];
    gait.sample_slice(0.0, &mut phi, &mut phi_dot)
        .map_err(|_| LocomotionError::GaitDof { gait: gait.dof(), joints })?;
    for k in 0..joints {
        if phi[k].abs() > params.joint_limit_rad {
            phi[k] = phi[k].clamp(-params.joint_limit_rad, params.joint_limit_rad);
            phi_dot[k] = 0.0;
        }
    }
    sim.set_gait(gait)?;
    sim.set_shape(&phi, &phi_dot, 0.0)?;

    let every = ((0.01 / dt_s).round() as usize).max(1);
    let mut cm_path = Vec::with_capacity(steps / every + 2);
    let mut snapshots = Vec::with_capacity(snapshot_times_s.len());
    let mut pending: Vec<f64> = snapshot_times_s.iter().copied().filter(|t| t.is_finite()).collect();
    pending.sort_by(f64::total_cmp);
    let mut next_snap = 0;
    let start = sim.cm_position_m();
    let heading0 = sim.heading_rad();
    let mut fwd_integral = 0.0;
    let mut fwd_prev = sim.forward_velocity_m_s();
    for step in 0..=steps {
        let t = sim.time_s();
        if step % every == 0 || step == steps {
            cm_path.push(CmSample { t_s: t, cm_m: sim.cm_position_m(), heading_rad: sim.heading_rad() });
        }
        while next_snap < pending.len() && pending[next_snap] <= t + 0.5 * dt_s {
            let mut centres = vec![DVec2::ZERO; params.links];
            sim.link_positions_m(&mut centres);
            snapshots.push(BodySnapshot {
                t_s: t,
                link_centres_m: centres,
                link_angles_rad: sim.link_angles_rad().to_vec(),
            });
            next_snap += 1;
        }
        if step == steps {
            break;
        }
        sim.step(dt_s)?;
        let fwd = sim.forward_velocity_m_s();
        fwd_integral += 0.5 * (fwd + fwd_prev) * dt_s;
        fwd_prev = fwd;
    }
    let elapsed = sim.time_s();
    Ok(Trajectory {
        cm_path,
        snapshots,
        average_forward_speed_m_s: if elapsed > 0.0 { fwd_integral / elapsed } else { 0.0 },
        net_displacement_m: sim.cm_position_m() - start,
        heading_change_rad: sim.heading_rad() - heading0,
        clamps: sim.clamp_stats(),
    })
}
