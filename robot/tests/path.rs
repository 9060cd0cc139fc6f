//! Paths of segments: derivatives against finite differences (position, velocity,
//! orientation, angular velocity), the seed's back-and-forth line as two segments
//! repeated forever, closure of repeated paths, the end at rest.

use glam::{DMat3, DVec3};
use robot::path::{Move, Path, PathError, Repeat};
use robot::spatial::{rot_from_axis_angle, rot_log};
use robot::trajectory::{Line, Profile, Trajectory};

fn square() -> Path {
    let m = |by: [f64; 3], turn: [f64; 3], profile| Move::Pose {
        by_m: DVec3::from_array(by),
        turn_rad: DVec3::from_array(turn),
        duration_s: 2.0,
        profile,
    };
    let moves = [
        m([0.0, 0.1, 0.0], [0.0, 0.0, 0.3], Profile::Quintic),
        Move::Hold { duration_s: 0.5 },
        m([0.0, 0.0, -0.1], [0.2, 0.0, 0.0], Profile::Trapezoid { blend_fraction: 0.25 }),
        m([0.0, -0.1, 0.0], [0.0, 0.0, -0.3], Profile::Quintic),
        m([0.0, 0.0, 0.1], [-0.2, 0.0, 0.0], Profile::Quintic),
    ];
    // The turns do not commute: closed in position, not in orientation, so run once.
    Path::new(DVec3::new(0.5, 0.0, 0.4), &moves, Repeat::Times(1)).unwrap()
}

#[test]
fn derivatives_match_finite_differences() {
    let p = square();
    let r0 = rot_from_axis_angle(DVec3::new(0.0, 1.0, 0.0), 1.0);
    let h = 1e-6;
    for k in 1..400 {
        let t = k as f64 * 0.0431;
        // Skip the corners of the trapezoid and the segment boundaries.
        let corners = [2.0, 2.5, 3.0, 4.0, 4.5, 6.5, 8.5];
        if corners.iter().any(|c| ((t % 8.5) - c).abs() < 1e-3 || (t % 8.5) < 1e-3) {
            continue;
        }
        let s = p.sample_pose(t, &r0);
        let (a, b) = (p.sample_pose(t - h, &r0), p.sample_pose(t + h, &r0));
        assert!(((b.p - a.p) / (2.0 * h) - s.v).length() < 1e-6, "v at {t}");
        assert!(((b.v - a.v) / (2.0 * h) - s.a).length() < 1e-4, "a at {t}");
        let w = rot_log(b.rot * a.rot.transpose()) / (2.0 * h);
        assert!((w - s.w).length() < 1e-6, "w at {t}: {w:?} vs {:?}", s.w);
        assert!(((b.w - a.w) / (2.0 * h) - s.dw).length() < 1e-4, "dw at {t}");
        assert_eq!(s.p, p.sample(t).p);
    }
}

#[test]
fn the_back_and_forth_line_is_two_segments_repeated_forever() {
    let line = Line {
        start: DVec3::new(1.70711, 0.0, 1.90711),
        direction: -DVec3::Z,
        length_m: 0.35,
        duration_s: 5.0,
        profile: Profile::Quintic,
    };
    let seed = Trajectory::BackAndForth(line);
    let leg = |dz: f64| Move::Pose {
        by_m: DVec3::new(0.0, 0.0, dz),
        turn_rad: DVec3::ZERO,
        duration_s: 5.0,
        profile: Profile::Quintic,
    };
    let path = Trajectory::Path(Path::new(line.start, &[leg(-0.35), leg(0.35)], Repeat::Forever).unwrap());
    assert_eq!(path.horizon_s(), seed.horizon_s());
    assert_eq!(path.duration_s(), None);
    for k in 0..=40_000 {
        let t = k as f64 * 1e-3;
        let (a, b) = (seed.sample(t), path.sample(t));
        assert!((a.p - b.p).length() < 1e-12, "p at {t}: {:?} vs {:?}", a.p, b.p);
        assert!((a.v - b.v).length() < 1e-12 && (a.a - b.a).length() < 1e-12, "v, a at {t}");
        assert_eq!(path.sample_pose(t, &DMat3::IDENTITY).rot, DMat3::IDENTITY);
    }
}

#[test]
fn a_repeated_path_must_be_closed_and_a_finished_one_rests_at_its_end() {
    let open =
        [Move::Pose { by_m: DVec3::X * 0.1, turn_rad: DVec3::ZERO, duration_s: 1.0, profile: Profile::Constant }];
    let e = Path::new(DVec3::ZERO, &open, Repeat::Forever).unwrap_err();
    assert!(matches!(e, PathError::NotClosed { distance_m, .. } if (distance_m - 0.1).abs() < 1e-12), "{e}");
    assert!(matches!(Path::new(DVec3::ZERO, &[], Repeat::Times(1)), Err(PathError::Count(0))));
    let once = Path::new(DVec3::ZERO, &open, Repeat::Times(1)).unwrap();
    let end = once.sample_pose(5.0, &DMat3::IDENTITY);
    assert!((end.p - DVec3::X * 0.1).length() < 1e-12);
    assert_eq!((end.v, end.a, end.w), (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO));
    // Constant speed inside the move.
    assert!((once.sample(0.5).v - DVec3::X * 0.1).length() < 1e-12);
    // Two passes of a closed turn: the orientation comes back.
    let turn =
        |z: f64| Move::Pose { by_m: DVec3::ZERO, turn_rad: DVec3::Z * z, duration_s: 1.0, profile: Profile::Quintic };
    let p = Path::new(DVec3::ZERO, &[turn(0.5), turn(-0.5)], Repeat::Times(2)).unwrap();
    assert_eq!(p.duration_s(), Some(4.0));
    let r = p.sample_pose(1.0, &DMat3::IDENTITY).rot;
    assert!(rot_log(r).distance(DVec3::Z * 0.5) < 1e-12);
    assert!(rot_log(p.sample_pose(4.5, &DMat3::IDENTITY).rot).length() < 1e-12);
}
