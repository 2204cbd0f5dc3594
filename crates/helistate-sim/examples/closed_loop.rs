use helistate_sim::closed_loop::{Feedback, Scenario, simulate};
fn main() {
    let name = std::env::args().nth(1).unwrap_or("a109".into());
    let sc = Scenario::paper(&name).unwrap();
    let mut base_sc = sc.clone();
    base_sc.sensors = sc.sensors.noise_free();
    let t0 = std::time::Instant::now();
    let base = simulate(&base_sc, Feedback::Truth, 0).unwrap();
    println!(
        "baseline {:.3} s wall for {} s, fallbacks {}/{}",
        t0.elapsed().as_secs_f64(),
        sc.duration,
        base.fallbacks,
        base.frames
    );
    let eul = |q: &[f64; 4]| {
        let u = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[3], q[0], q[1], q[2],
        ));
        let e = u.euler_angles();
        [e.0, e.1, e.2]
    };
    for fb in Feedback::ALL {
        match simulate(&sc, fb, 1) {
            Ok(o) => {
                let r = &o.record;
                let n = r.t.len().min(base.record.t.len());
                let mut sth = 0.0;
                let mut sph = 0.0;
                for i in 0..n {
                    let a = eul(&r.quaternion[i]);
                    let b = eul(&base.record.quaternion[i]);
                    sph += (a[0] - b[0]).powi(2);
                    sth += (a[1] - b[1]).powi(2);
                }
                let att = |e: &helistate_sim::closed_loop::Estimates| {
                    let mut s = 0.0;
                    let mut p = 0.0;
                    let mut m = 0;
                    for i in 0..r.t.len() {
                        if !e.valid[i] {
                            continue;
                        };
                        let a = eul(&e.quaternion[i]);
                        let b = eul(&r.quaternion[i]);
                        s += (0..3)
                            .map(|k| {
                                let d = a[k] - b[k];
                                let d = (d + std::f64::consts::PI)
                                    .rem_euclid(std::f64::consts::TAU)
                                    - std::f64::consts::PI;
                                d * d
                            })
                            .sum::<f64>()
                            / 3.0;
                        p += (0..3)
                            .map(|k| (e.position[i][k] - r.position[i][k]).powi(2))
                            .sum::<f64>()
                            / 3.0;
                        m += 1;
                    }
                    ((s / m as f64).sqrt().to_degrees(), (p / m as f64).sqrt())
                };
                let nees: f64 = r.nees.iter().map(|x| x[0]).sum::<f64>() / r.nees.len() as f64;
                let neesp: f64 = r.nees.iter().map(|x| x[1]).sum::<f64>() / r.nees.len() as f64;
                println!(
                    "{:>15}: dθ {:.3}° dφ {:.3}°  est att/pos filter {:?} dr {:?} sensors {:?} nees {:.2} {:.2} fb {}",
                    fb.name(),
                    (sth / n as f64).sqrt().to_degrees(),
                    (sph / n as f64).sqrt().to_degrees(),
                    att(&r.filter),
                    att(&r.dead_reckoning),
                    att(&r.sensors),
                    nees,
                    neesp,
                    o.fallbacks
                );
            }
            Err(e) => println!("{:>15}: {e}", fb.name()),
        }
    }
}
