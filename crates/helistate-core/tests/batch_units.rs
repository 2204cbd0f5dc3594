//! The batch runner on tiny recordings whose every output is known: the merge order, the
//! first rows with estimates, and the gyro announcement that lets an aiding sample between
//! gyro samples meet an interpolated rate — checked against the streaming Navigator fed by
//! hand. Written against `cargo mutants` survivors.

use helistate_core::kalman::UpdateReport;
use helistate_core::navigator::batch::{
    self, AttitudeState, NavigationInputs, NavigationSink, PositionState, Stream,
};
use helistate_core::{AttitudeConfig, AttitudeFilter, Navigator, NavigatorConfig};

#[derive(Default)]
struct Rows {
    attitude: Vec<(usize, f64, [f64; 4])>,
    position: Vec<(usize, [f64; 3])>,
    aiding: Vec<(Stream, usize)>,
}

impl NavigationSink<9> for Rows {
    fn estimate(
        &mut self,
        k: usize,
        t: f64,
        a: &AttitudeState<'_>,
        p: Option<&PositionState<'_, 9>>,
    ) {
        self.attitude.push((k, t, a.quaternion));
        if let Some(p) = p {
            self.position.push((k, p.position));
        }
    }
    fn aiding(&mut self, stream: Stream, j: usize, _r: &UpdateReport) {
        self.aiding.push((stream, j));
    }
}

const GYRO_T: [f64; 6] = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05];
const GYRO: [[f64; 3]; 6] = [
    [0.0; 3],
    [1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.5, 0.0, 0.0],
    [0.0; 3],
    [0.0; 3],
];
const REST: [f64; 3] = [0.0, 0.0, -9.806_65];

#[test]
fn rows_start_where_each_filter_runs_and_follow_the_merge_order() {
    // Attitude initialises with the aiding pair at 0.015 (row 2 is the first after it), the
    // position filter (prior velocity) with the GPS fix at 0.03 (row 3).
    let mut prior = NavigatorConfig::paper();
    prior.position.initial_velocity_source = helistate_core::position::VelocitySource::Prior;
    let inputs = NavigationInputs {
        gyro_t: &GYRO_T,
        gyro: &GYRO,
        accel_t: &GYRO_T,
        accel: &[REST; 6],
        inclinometer_t: &[0.015],
        inclinometer: &[[0.0, 0.0]],
        compass_t: &[0.015, 0.035],
        compass: &[0.0, 0.0],
        gps_t: &[0.03],
        gps: &[[1.0, 2.0, 3.0]],
        ..NavigationInputs::default()
    };
    let mut rows = Rows::default();
    let s = batch::run::<9>(&prior, &inputs, &mut rows).unwrap();
    assert_eq!((s.first_attitude, s.first_position), (2, 3));
    let ks: Vec<usize> = rows.attitude.iter().map(|r| r.0).collect();
    assert_eq!(ks, [2, 3, 4, 5]);
    assert_eq!(rows.attitude[0].1, 0.02);
    assert_eq!(rows.position[0], (3, [1.0, 2.0, 3.0]));
    assert_eq!(
        rows.aiding,
        [
            (Stream::Inclinometer, 0),
            (Stream::Compass, 0),
            (Stream::Gps, 0),
            (Stream::Compass, 1),
        ]
    );
    assert_eq!(s.compass.accepted + s.compass.skipped, 2);
    // Nothing ever initialises: the first rows are "never".
    let gyro_only = NavigationInputs {
        gyro_t: &GYRO_T,
        gyro: &GYRO,
        ..NavigationInputs::default()
    };
    let mut none = Rows::default();
    let s = batch::run::<9>(&NavigatorConfig::paper(), &gyro_only, &mut none).unwrap();
    assert_eq!((s.first_attitude, s.first_position), (6, 6));
    assert!(none.attitude.is_empty());
}

#[test]
fn an_aiding_sample_between_gyro_samples_meets_the_interpolated_rate() {
    // The compass at 0.015 sits between the gyro samples at 0.01 and 0.02: the batch runner
    // announces the one at 0.02, exactly as a streaming user who knows it would.
    let inputs = NavigationInputs {
        gyro_t: &GYRO_T,
        gyro: &GYRO,
        inclinometer_t: &[0.0],
        inclinometer: &[[0.0, 0.0]],
        compass_t: &[0.0, 0.015, 0.025],
        compass: &[0.0, 0.0, 0.0],
        ..NavigationInputs::default()
    };
    let mut rows = Rows::default();
    batch::run::<9>(&NavigatorConfig::paper(), &inputs, &mut rows).unwrap();
    // The navigator keeps an aiding sample until the next gyro sample arrives, so it always
    // meets the interpolated rate; a bare attitude filter without the announcement holds it.
    let streamed = {
        let mut nav = Navigator::<9>::new(&NavigatorConfig::paper()).unwrap();
        let mut out = Vec::new();
        let mut c = 1;
        for k in 0..GYRO_T.len() {
            nav.gyro(GYRO_T[k], &GYRO[k]).unwrap();
            if k == 0 {
                nav.inclinometers(0.0, 0.0, 0.0).unwrap();
                nav.compass(0.0, 0.0).unwrap();
            }
            // A row holds every sample up to its gyro time; later ones come after it.
            let q = nav.output().unwrap().attitude.q;
            out.push(helistate_core::rotation::to_xyzw(&q));
            while c < 3 && k + 1 < GYRO_T.len() && inputs.compass_t[c] < GYRO_T[k + 1] {
                nav.compass(inputs.compass_t[c], 0.0).unwrap();
                c += 1;
            }
        }
        out
    };
    let held = {
        let mut f = AttitudeFilter::<f64>::new(AttitudeConfig::paper()).unwrap();
        let mut out = Vec::new();
        let mut c = 1;
        for k in 0..GYRO_T.len() {
            f.propagate(GYRO_T[k], &GYRO[k]).unwrap();
            if k == 0 {
                f.update_inclinometers(0.0, 0.0, 0.0).unwrap();
                f.update_compass(0.0, 0.0).unwrap();
            }
            out.push(helistate_core::rotation::to_xyzw(&f.quaternion().unwrap()));
            while c < 3 && k + 1 < GYRO_T.len() && inputs.compass_t[c] < GYRO_T[k + 1] {
                f.update_compass(inputs.compass_t[c], 0.0).unwrap();
                c += 1;
            }
        }
        out
    };
    let announced = streamed;
    let batch: Vec<[f64; 4]> = rows.attitude.iter().map(|r| r.2).collect();
    assert_eq!(batch, announced);
    assert_ne!(
        batch, held,
        "the announcement must change the estimate here"
    );
}
