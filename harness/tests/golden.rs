//! The golden checks under `cargo test`: every scenario (and sweep case) in
//! specs/ is run and its summary compared with golden/<name>.snap by insta
//! (`cargo insta review` accepts; `cargo xtask bless` too). A golden
//! without a spec fails.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

#[test]
fn goldens_match() {
    let files = rns_harness::pipeline::discover(&root().join("specs")).unwrap();
    let scenarios = rns_harness::pipeline::load_all(&files, &[]).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = scenarios.iter().map(|s| s.name.clone()).collect();
    let orphans = rns_harness::golden::orphans(&root().join("golden"), &names);
    assert!(orphans.is_empty(), "goldens without a spec: {orphans:?}");
    let outcomes = rns_harness::pipeline::run(scenarios, 0, true, None);
    for o in &outcomes {
        insta::with_settings!({
            snapshot_path => root().join("golden"),
            prepend_module_to_snapshot => false,
            omit_expression => true,
        }, {
            insta::assert_snapshot!(o.scenario.name.as_str(), &o.summary);
        });
    }
}
