//! The scenario schema (`ScenarioFile`): TOML round trip, partial documents over the paper's
//! values, errors that name the key, and the built scenario equal to `Scenario::paper`.

use helistate_core::NavigatorConfig;
use helistate_core::tilt::InclinometerModel;
use helistate_sim::closed_loop::{PHYSICAL_INCLINOMETER_LAG, Scenario, ScenarioFile};
use std::path::Path;

#[test]
fn paper_document_builds_the_paper_scenario() {
    for v in ["a109", "xcell"] {
        let built = ScenarioFile::paper(v).build().unwrap();
        assert_eq!(built, Scenario::paper(v).unwrap());
    }
    assert_eq!(ScenarioFile::paper("xcell").duration, 10.0);
    assert_eq!(ScenarioFile::paper("a109").duration, 15.0);
    assert!(Scenario::paper("blimp").is_err());
}

#[test]
fn toml_round_trip_is_exact() {
    let mut doc = ScenarioFile::paper("xcell");
    doc.command.phi_deg = -12.345_678_9;
    doc.sensors.gps.faults.dropouts = vec![[1.0, 2.5]];
    doc.estimator.position.attitude_coupling_time = 0.0;
    doc.estimator.attitude.gyro.rate_noise_density = 1.234_567_890_123e-4;
    let text = doc.to_toml().unwrap();
    let back = ScenarioFile::from_toml(&text, "t", Path::new(".")).unwrap();
    assert_eq!(back, doc);
}

#[test]
fn a_partial_document_keeps_the_default_values_of_its_vehicle() {
    let text = "vehicle = \"xcell\"\n[sensors.gps]\nrate = 10.0\n[estimator]\ngps_sigma = 0.2\n";
    let doc = ScenarioFile::from_toml(text, "t", Path::new(".")).unwrap();
    let mut want = ScenarioFile::new("xcell");
    want.sensors.gps.rate = 10.0;
    want.estimator.position.gps_sigma = 0.2;
    assert_eq!(doc, want);
    assert_eq!(doc.duration, 10.0); // the X-Cell's, not the A109's
    // The default is the paper's experiment but for physical inclinometers, and an
    // estimator that knows them.
    let mut paper = ScenarioFile::paper("xcell");
    assert_eq!(paper.sensors.inclinometer.model, InclinometerModel::Gravity);
    paper.sensors.inclinometer.model = InclinometerModel::SpecificForce;
    paper.sensors.inclinometer.lag = PHYSICAL_INCLINOMETER_LAG;
    paper.estimator.attitude.inclinometer_model = InclinometerModel::SpecificForce;
    paper.estimator.attitude.inclinometer_lag = PHYSICAL_INCLINOMETER_LAG;
    assert_eq!(ScenarioFile::new("xcell"), paper);
    let est: NavigatorConfig = doc.estimator;
    assert_eq!(est.attitude, paper.estimator.attitude);
}

#[test]
fn errors_name_the_key_the_user_wrote() {
    let cases = [
        ("durration = 1.0\n", "durration", "unknown field"),
        (
            "[sensors.gps]\nsigma = \"x\"\n",
            "sensors.gps.sigma",
            "invalid type",
        ),
        ("[command]\ntheta = 0.3\n", "command.theta", "unknown field"),
        ("[estimator]\ngps_sigma = -1.0\n", "estimator", "gps_sigma"),
        (
            "[controller]\nfactorisation = \"lqr\"\n",
            "controller.factorisation",
            "unknown variant",
        ),
        ("vehicle = 3\n", "vehicle", "expected a string"),
        ("[[x]]\n=", "t", "not valid TOML"),
    ];
    for (text, field, message) in cases {
        let e = ScenarioFile::from_toml(text, "t", Path::new(".")).unwrap_err();
        assert_eq!(e.field, field, "{text:?}: {e}");
        assert!(e.message.contains(message), "{text:?}: {e}");
    }
    // Range errors come from the build, in the document's own units.
    let mut doc = ScenarioFile::paper("a109");
    doc.command.theta_deg = 45.0;
    let e = doc.build().unwrap_err();
    assert_eq!(e.field, "command.theta_deg");
    assert!(
        e.message
            .contains("value 45 is out of range (allowed: [-30, 30])"),
        "{e}"
    );
    doc = ScenarioFile::paper("a109");
    doc.vehicle = "no/such/file.toml".into();
    assert_eq!(doc.build().unwrap_err().field, "vehicle");
}

#[test]
fn every_failure_converts_into_the_crates_error() {
    use helistate_sim::Error;
    use helistate_sim::closed_loop::{Feedback, simulate};
    fn run(doc: &ScenarioFile) -> Result<usize, Error> {
        let sc = doc.build()?;
        Ok(simulate(&sc, Feedback::Truth, 0)?.record.t.len())
    }
    let mut doc = ScenarioFile::paper("xcell");
    doc.duration = 0.05;
    doc.command.start = 0.0;
    assert_eq!(run(&doc).unwrap(), 6);
    doc.sensors.gps.rate = 3.0;
    let e = run(&doc).unwrap_err();
    assert!(
        matches!(&e, Error::Field(f) if f.field == "sensors.gps.rate"),
        "{e}"
    );
    assert!(e.to_string().starts_with("sensors.gps.rate: "), "{e}");
}
