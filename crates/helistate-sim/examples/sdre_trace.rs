use helistate_sim::heli::{Helicopter, HelicopterParams, TrimCondition};
use helistate_sim::sdre::{Command, Sdre};
fn main() {
    let name = std::env::args().nth(1).unwrap_or("a109".into());
    let h = Helicopter::new(HelicopterParams::builtin(&name).unwrap());
    let trim = h
        .trim(TrimCondition {
            airspeed: 0.0,
            climb_rate: 0.0,
            sideslip: 0.0,
        })
        .unwrap();
    let mut ctl = Sdre::new(&trim);
    let mut s = trim.state;
    let mut u = trim.controls;
    let dt = 0.005;
    let d = std::f64::consts::PI / 180.0;
    let cmd = Command {
        phi: -30.0 * d,
        theta: 20.0 * d,
        psi: 0.0,
        height: 0.0,
    };
    let rate = 10f64.to_radians();
    let mut shaped = Command {
        phi: 0.0,
        theta: 0.0,
        psi: 0.0,
        height: 0.0,
    };
    for k in 0..(12.0 / dt) as usize {
        if k % 4 == 0 {
            let step = rate * 4.0 * dt;
            shaped.phi += (cmd.phi - shaped.phi).clamp(-step, step);
            shaped.theta += (cmd.theta - shaped.theta).clamp(-step, step);
            u = ctl.control(&h, &s, &u, &shaped, 4.0 * dt);
        }
        s = h.step(&s, &u, dt);
        if k % 100 == 0 {
            let (phi, theta, psi) = s.attitude.euler_angles();
            let l = h.loads(&s, &u);
            println!(
                "t {:.1} phi {:.1} th {:.1} psi {:.1} h {:.1} v [{:.1} {:.1} {:.1}] u [{:.1} {:.1} {:.1} {:.1}] mu {:.2} fb {}",
                k as f64 * dt,
                phi / d,
                theta / d,
                psi / d,
                -s.position.z,
                s.velocity.x,
                s.velocity.y,
                s.velocity.z,
                u[0] / d,
                u[1] / d,
                u[2] / d,
                u[3] / d,
                l.advance_ratio,
                ctl.fallbacks
            );
        }
    }
}
