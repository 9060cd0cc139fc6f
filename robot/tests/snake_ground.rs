//! The robot file's snake as the planar snake of locomotion (`robot::snake::ground`):
//! numbers recomputed here from `config/robots/snake.toml`'s own values, the planar
//! variant, refusals, and the seed snake slithering forward within its joint limits.

use glam::{DMat3, DVec3};
use robot::Model;
use robot::snake::gaits::Serpenoid;
use robot::snake::ground::{FrictionAndGains, GroundSnakeError, PlanarSnake};
use robot::snake::locomotion::{SnakeParams, SnakeSim, simulate};
use robot::spec::RobotSpec;

const SNAKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/snake.toml");

fn parse<const N: usize>(text: &str) -> Model<N> {
    RobotSpec::parse(text, "snake.toml").unwrap().chain.into_model::<N>().unwrap()
}

fn snake_text() -> String {
    std::fs::read_to_string(SNAKE).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

/// One DH row of the file, as the TOML says it.
struct Row {
    a_m: f64,
    alpha_rad: f64,
    radius_m: f64,
    mass_kg: f64,
    lower_rad: f64,
    upper_rad: f64,
    effort_nm: f64,
}

fn rows(text: &str) -> (Vec<Row>, DVec3) {
    let doc: toml::Value = toml::from_str(text).unwrap();
    let f = |v: &toml::Value, k: &str| v.get(k).and_then(toml::Value::as_float).unwrap_or_else(|| panic!("{k} in {v}"));
    let g = doc["gravity_m_s2"].as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect::<Vec<_>>();
    let rows = doc["dh"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let (j, c) = (&r["joint"], &r["link"]["solid_cylinder"]);
            assert_eq!(f(r, "theta_deg"), 0.0);
            assert_eq!(f(r, "d_m"), 0.0);
            Row {
                a_m: f(r, "a_m"),
                alpha_rad: f(r, "alpha_deg").to_radians(),
                radius_m: f(c, "radius_m"),
                mass_kg: f(c, "mass_kg"),
                lower_rad: f(j, "lower_deg").to_radians(),
                upper_rad: f(j, "upper_deg").to_radians(),
                effort_nm: f(j, "effort_limit_nm"),
            }
        })
        .collect();
    (rows, -DVec3::new(g[0], g[1], g[2]).normalize())
}

/// Joint `i` (0-based) turns about `z_{i-1}` = Rx(alpha_1) .. Rx(alpha_{i-1}) e_z (theta = d = 0).
fn yaw_rows(rows: &[Row], up: DVec3) -> Vec<usize> {
    let mut rot = DMat3::IDENTITY;
    let mut yaw = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        if (rot.z_axis.dot(up).abs() - 1.0).abs() < 1e-12 {
            yaw.push(i);
        }
        rot *= DMat3::from_rotation_x(r.alpha_rad);
    }
    yaw
}

#[test]
fn from_model_on_the_seed_snake_gives_the_files_numbers() {
    let text = snake_text();
    let (rows, up) = rows(&text);
    let yaw = yaw_rows(&rows, up);
    // The file's header: odd joints pitch, even joints (2, 4, .., 10) yaw.
    assert_eq!(yaw, vec![1, 3, 5, 7, 9]);
    let ground = FrictionAndGains { c_t: 0.7, c_n: 7.0, kp: 15.0, kd: 3.0 };
    let s = PlanarSnake::from_model(&parse::<10>(&text), &ground).unwrap();
    let p = s.params;
    // Planar links: the pieces between the yaw joints, two modules across a held pitch
    // joint: length 2a, mass 2m, one cylinder's transverse inertia m (3 r^2 + L^2) / 12.
    let (a, m, r) = (rows[2].a_m, rows[2].mass_kg + rows[3].mass_kg, rows[2].radius_m);
    let l = 2.0 * a;
    assert_eq!(p.links, yaw.len() + 1);
    assert!(close(p.half_length_m, l / 2.0), "{}", p.half_length_m);
    assert!(close(p.mass_kg, m), "{}", p.mass_kg);
    assert!(close(p.inertia_kg_m2, m * (3.0 * r * r + l * l) / 12.0), "{}", p.inertia_kg_m2);
    let limit = yaw.iter().map(|&i| (-rows[i].lower_rad).min(rows[i].upper_rad)).fold(f64::INFINITY, f64::min);
    let effort = yaw.iter().map(|&i| rows[i].effort_nm).fold(f64::INFINITY, f64::min);
    assert!(close(p.joint_limit_rad, limit) && close(limit, 45f64.to_radians()), "{}", p.joint_limit_rad);
    assert!(close(p.max_torque_nm, effort) && effort == 5.0, "{}", p.max_torque_nm);
    assert_eq!((p.c_t, p.c_n, p.kp, p.kd), (0.7, 7.0, 15.0, 3.0));
    assert_eq!(SnakeParams::from_model(&parse::<10>(&text), &ground).unwrap(), p);
    assert_eq!(s.planar_joints, yaw);
    assert_eq!(s.held_joints, vec![0, 2, 4, 6, 8]);
    // The robot's own end pieces are single modules; the planar snake's ends are full links.
    let (m1, a1, r1) = (rows[0].mass_kg, rows[0].a_m, rows[0].radius_m);
    for end in [&s.pieces[0], &s.pieces[5]] {
        assert!(close(end.length_m, a1) && close(end.mass_kg, m1), "{end:?}");
        assert!(close(end.inertia_kg_m2, m1 * (3.0 * r1 * r1 + a1 * a1) / 12.0), "{end:?}");
    }
    assert!(!s.exact());
    let total_a: f64 = rows.iter().map(|r| r.a_m).sum();
    let total_m: f64 = rows.iter().map(|r| r.mass_kg).sum();
    assert!(close(s.robot_length_m(), total_a) && close(s.robot_mass_kg(), total_m));
    assert!(close(p.body_length_m(), total_a + 2.0 * a), "the ends are one module longer each");
}

#[test]
fn the_planar_variant_is_its_ten_modules_exactly() {
    let (rows, _) = rows(&snake_text());
    let planar = robot::snake::planar_model(&parse::<10>(&snake_text())).unwrap();
    let s = PlanarSnake::from_model(&planar, &FrictionAndGains::liljeback()).unwrap();
    let (a, m, r) = (rows[0].a_m, rows[0].mass_kg, rows[0].radius_m);
    let p = s.params;
    assert_eq!(p.links, 10, "joint 1, at the base, has no body before it");
    assert_eq!(s.planar_joints, (1..10).collect::<Vec<_>>());
    assert_eq!(s.held_joints, vec![0]);
    assert!(close(p.half_length_m, a / 2.0) && close(p.mass_kg, m));
    assert!(close(p.inertia_kg_m2, m * (3.0 * r * r + a * a) / 12.0));
    assert!(s.exact());
    assert_eq!((p.c_t, p.c_n, p.kp, p.kd), (1.0, 10.0, 20.0, 5.0));
}

#[test]
fn models_that_are_not_a_flat_snake_are_refused() {
    let g = FrictionAndGains::liljeback();
    let text = snake_text();
    let arm = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml")).unwrap();
    let e = PlanarSnake::from_model(&parse::<3>(&arm), &g).unwrap_err();
    assert!(matches!(e, GroundSnakeError::NotStraight { .. }), "{e}");
    let no_gravity = text.replace("gravity_m_s2 = [0.0, -9.81, 0.0]", "gravity_m_s2 = [0.0, 0.0, 0.0]");
    assert_eq!(PlanarSnake::from_model(&parse::<10>(&no_gravity), &g), Err(GroundSnakeError::NoGravity));
    // Gravity along -z: the ground is x-y, joint 1 now yaws and the body still lies on it.
    let z_up = text.replace("gravity_m_s2 = [0.0, -9.81, 0.0]", "gravity_m_s2 = [0.0, 0.0, -9.81]");
    let s = PlanarSnake::from_model(&parse::<10>(&z_up), &g).unwrap();
    assert_eq!(s.planar_joints, vec![2, 4, 6, 8], "joint 1 at the base pushes against nothing");
    assert!(s.exact(), "five pairs of modules");
    // Gravity along x: the body stands up.
    let x_up = text.replace("gravity_m_s2 = [0.0, -9.81, 0.0]", "gravity_m_s2 = [-9.81, 0.0, 0.0]");
    let e = PlanarSnake::from_model(&parse::<10>(&x_up), &g).unwrap_err();
    assert!(matches!(e, GroundSnakeError::NotStraight { .. }), "{e}");
    // A module heavier than the others: the links differ.
    let heavy = text.replacen("radius_m = 0.03, mass_kg = 0.25", "radius_m = 0.03, mass_kg = 0.3", 5);
    let e = PlanarSnake::from_model(&parse::<10>(&heavy), &g).unwrap_err();
    assert!(matches!(e, GroundSnakeError::UnequalLinks { what: "mass_kg", .. }), "{e}");
    // A pitch joint whose limits exclude 0 cannot hold the body flat.
    let bent = text.replacen("name = \"theta3\", lower_deg = -45.0", "name = \"theta3\", lower_deg = 5.0", 1);
    let e = PlanarSnake::from_model(&parse::<10>(&bent), &g).unwrap_err();
    assert!(matches!(e, GroundSnakeError::CannotHoldZero { joint_number: 3, .. }), "{e}");
    // A tilted joint axis (alpha -60 deg): neither yaw nor pitch.
    let tilted = text.replacen("alpha_deg = -90.0", "alpha_deg = -60.0", 1);
    let e = PlanarSnake::from_model(&parse::<10>(&tilted), &g).unwrap_err();
    assert!(matches!(e, GroundSnakeError::TiltedAxis { joint_number: 2, .. }), "{e}");
}

/// Liljeback's gait (A = 30 deg, omega = 70 deg/s, beta = 40 deg), as `rtbot snake` runs it.
fn gait(joints: usize, gamma_deg: f64) -> Serpenoid {
    Serpenoid::time_form(joints, 30f64.to_radians(), 70f64.to_radians(), 40f64.to_radians(), gamma_deg.to_radians())
        .unwrap()
}

#[test]
fn the_seed_snake_slithers_forward_within_its_joint_limits() {
    let p = SnakeParams::from_model(&parse::<10>(&snake_text()), &FrictionAndGains::liljeback()).unwrap();
    let dt = p.stable_step_s().min(1e-3);
    let tr = simulate(&p, gait(p.links - 1, 0.0), 20.0, dt, &[]).unwrap();
    // Measured: 0.105 m/s, (2.10, 0.10) m over 20 s.
    assert!(tr.average_forward_speed_m_s > 0.05, "{}", tr.average_forward_speed_m_s);
    assert!(tr.net_displacement_m.x > 1.0 && tr.net_displacement_m.x > 5.0 * tr.net_displacement_m.y.abs());
    assert_eq!(tr.clamps.clamped_samples, 0, "30 deg stays inside the 45 deg limits");
    // The joints themselves (not only their references) stay inside the limits.
    let mut sim = SnakeSim::new(p).unwrap();
    sim.set_gait(gait(p.links - 1, 0.0)).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..(10.0 / dt) as usize {
        sim.step(dt).unwrap();
        worst = (0..p.links - 1).map(|k| sim.joint_angle_rad(k).unwrap().abs()).fold(worst, f64::max);
    }
    assert!(worst > 25f64.to_radians() && worst < p.joint_limit_rad, "{} deg", worst.to_degrees());
    // Isotropic friction: no progress, as for Liljeback's snake.
    let iso = simulate(&SnakeParams { c_n: p.c_t, ..p }, gait(p.links - 1, 0.0), 20.0, dt, &[]).unwrap();
    assert!(iso.net_displacement_m.length() < 1e-9, "{:?}", iso.net_displacement_m);
}
