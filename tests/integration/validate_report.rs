//! The quick validation report (`tecpiv validate --quick`): every section runs at reduced
//! size and each checked number holds its bound; the bounds come from the analytic fields
//! (errors against the exact vortex, zone and series), never from a previous run's output.

use tecpiv::report::{run, Options};

#[test]
fn validate_quick_report_holds_its_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let report = run(&Options {
        quick: true,
        dir: dir.path().to_path_buf(),
        ..Options::default()
    })
    .unwrap();
    for c in report.checks() {
        println!("{} = {} ({:?})", c.name, c.value, c.bound);
    }
    let failed = report.failed();
    assert!(failed.is_empty(), "checks outside their bounds: {failed:?}");
    // Every section of the paper and beyond is there, with the numbers the issue names.
    for name in [
        "rankine/multipass_rms",
        "rankine/multipass_peak_locking_sigma",
        "shear/250_width",
        "shear/125_position_px",
        "window/32_multipass_rms",
        "overlap/75_multipass_rms",
        "density/threshold",
        "cumulative/20_lagrangian_s1_rms",
        "cumulative/40_eulerian_strain_rms",
        "polygon/worst_error_per_path",
        "large/vectors",
        "fault/overshoot",
        "narrow/64_peak_strain",
        "texture/uneven_localnorm_rms",
    ] {
        assert!(report.check(name).is_some(), "no check {name}");
    }
    if std::env::var("TECPIV_REQUIRE_GPU").is_ok_and(|v| v == "1") {
        assert!(report.check("gpu/single_max_difference_px").is_some());
    }
    let index = std::fs::read_to_string(dir.path().join("index.md")).unwrap();
    assert_eq!(index.matches("\n## ").count(), report.sections.len());
    for s in &report.sections {
        for f in &s.figures {
            let png = std::fs::read(dir.path().join(f)).unwrap();
            assert_eq!(&png[1..4], b"PNG", "{f}");
        }
    }
}
