use robot::gaits::*;
use robot::locomotion::*;

#[test]
fn explore() {
    let p = SnakeParams::liljeback();
    let g = Serpenoid::time_form(9, 30f64.to_radians(), 120f64.to_radians(), 40f64.to_radians(), 0.0).unwrap();
    for dt in [2e-3, 1e-3, 5e-4] {
        let tr = simulate(&p, g, 20.0, dt, &[]).unwrap();
        println!("dt {dt} aniso: disp {:?} fwd {:.5} heading {:.4} clamps {:?}", tr.net_displacement_m, tr.average_forward_speed_m_s, tr.heading_change_rad, tr.clamps);
    }
    let mut pi = p; pi.c_n = pi.c_t;
    let tr = simulate(&pi, g, 20.0, 1e-3, &[]).unwrap();
    println!("iso: disp {:?} fwd {:.3e} heading {:.4}", tr.net_displacement_m, tr.average_forward_speed_m_s, tr.heading_change_rad);
    for gam in [-10.0f64, 10.0] {
        let tr = simulate(&p, g.with_offset(gam.to_radians()).unwrap(), 20.0, 1e-3, &[]).unwrap();
        println!("gamma {gam}: disp {:?} fwd {:.4} heading {:.4}", tr.net_displacement_m, tr.average_forward_speed_m_s, tr.heading_change_rad);
    }
}
