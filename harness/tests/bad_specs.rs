//! The bad-spec corpus: every file in tests/bad_specs/ must fail to load with
//! a located, helpful message; the message is snapshotted (one snapshot per
//! file, named after it, in tests/snapshots/). A spec that loads is a failure:
//! the case is not exercising validation.

use std::path::Path;

#[test]
fn every_bad_spec_fails_with_a_located_message() {
    let dir = Path::new("tests/bad_specs");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 15, "the corpus has {} files", files.len());
    for f in &files {
        let stem = f.file_stem().unwrap().to_str().unwrap().to_string();
        let err = match rns_harness::validate::load(f, &[]) {
            Ok(_) => panic!("{} loaded, but it is in the bad-spec corpus", f.display()),
            Err(e) => e,
        };
        // Every error names the file; all but whole-file ones give line and column.
        for e in &err.0 {
            assert_eq!(e.file, *f);
        }
        assert!(err.0.iter().any(|e| e.line.is_some()), "{stem}: no error is located:\n{err}");
        insta::assert_snapshot!(stem.as_str(), err.to_string());
    }
}

#[test]
fn the_corpus_base_is_valid() {
    // The corpus files are one valid spec with one defect each; without the defect it loads.
    let text = std::fs::read_to_string("tests/bad_specs/unknown_field.toml").unwrap().replace("durration = 2.0\n", "");
    let v = rns_harness::validate::load_str(Path::new("tests/bad_specs/fixed.toml"), text, &[]);
    assert!(v.is_ok(), "{}", v.err().map(|e| e.to_string()).unwrap_or_default());
}

#[test]
fn set_overrides_are_validated_like_the_file() {
    let text = std::fs::read_to_string("tests/bad_specs/unknown_field.toml").unwrap().replace("durration = 2.0\n", "");
    let f = Path::new("tests/bad_specs/fixed.toml");
    let set = |s: &str| rns_harness::overrides::Set::parse(s).unwrap();
    let ok = rns_harness::validate::load_str(
        f,
        text.clone(),
        &[set("plant.kind=reference"), set("controller.kp_scale.left_arm=0.1")],
    )
    .unwrap();
    assert_eq!(ok[0].spec.plant.kind, rns_harness::plant::PlantKind::Reference);
    assert!((ok[0].config.kp[10] - 3.0).abs() < 1e-12, "left_arm_joint_1 Kp scaled: {:?}", ok[0].config.kp);
    let err =
        rns_harness::validate::load_str(f, text.clone(), &[set("plant.kindd=reference")]).unwrap_err().to_string();
    assert!(err.contains("unknown field `kindd`") && err.contains("plant"), "{err}");
    let err =
        rns_harness::validate::load_str(f, text, &[set("controller.driven=[\"right_armm\"]")]).unwrap_err().to_string();
    assert!(err.contains("did you mean `right_arm`?"), "{err}");
}
