//! The JSON Schema is current, and every spec in specs/ (and the `xtask new`
//! template) validates against it and loads.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

#[test]
fn schema_file_is_current() {
    let path = root().join("specs/scenario.schema.json");
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(on_disk == rns_harness::spec::json_schema(), "{} is stale: run `cargo xtask schema`", path.display());
}

#[test]
fn generated_docs_are_current() {
    let path = root().join("docs/spec-format.md");
    let on_disk = std::fs::read_to_string(&path).unwrap();
    let fresh = rns_harness::docs::regenerate(&on_disk).unwrap();
    assert!(on_disk == fresh, "{}: the generated tables are stale: run `cargo xtask schema`", path.display());
    // The tables are really there (the test exercises the generation).
    assert!(fresh.contains("| `plant.dt` | `0.0005` |"), "defaults table lacks plant.dt");
    assert!(fresh.contains("| `controller.sigma_threshold` | `0.001` |"), "defaults table lacks sigma_threshold");
    assert!(fresh.contains("| `<base>_torque_change` | Nm |"), "signals table lacks the base torque change");
}

#[test]
fn every_spec_validates_against_the_schema_and_loads() {
    let schema: serde_json::Value = serde_json::from_str(&rns_harness::spec::json_schema()).unwrap();
    let validator = jsonschema::validator_for(&schema).expect("the schema compiles");
    let files = rns_harness::pipeline::discover(&root().join("specs")).unwrap();
    assert!(files.len() >= 3);
    // What `cargo xtask new` writes (robot planar2), as if in specs/.
    let model = rns_controller::Model::load(root().join("models/planar2.toml")).unwrap();
    let template = rns_harness::scaffold::scaffold("template", "planar2", "models/planar2.toml", &model).unwrap();
    let texts = files.iter().map(|f| (f.clone(), std::fs::read_to_string(f).unwrap()));
    for (f, text) in texts.chain([(root().join("specs/template.toml"), template)]) {
        let f = &f;
        let doc: toml::Value = toml::from_str(&text).unwrap();
        let json = serde_json::to_value(&doc).unwrap();
        let errors: Vec<String> = validator.iter_errors(&json).map(|e| format!("{}: {e}", e.instance_path)).collect();
        assert!(errors.is_empty(), "{}: {errors:#?}", f.display());
        assert!(text.starts_with("#:schema "), "{}: no `#:schema` line for editors", f.display());
        let loaded = rns_harness::validate::load_str(f, text, &[]);
        assert!(loaded.is_ok(), "{}", loaded.err().map(|e| e.to_string()).unwrap_or_default());
    }
    // And the schema rejects what the types reject (it is exercising `additionalProperties`).
    let bad: toml::Value =
        toml::from_str("robot = \"x\"\nbogus = 1\n[scenario]\nname = \"a\"\nduration = 1.0\n").unwrap();
    assert!(!validator.is_valid(&serde_json::to_value(&bad).unwrap()));
}

#[test]
fn the_documented_example_is_a_valid_spec() {
    let doc = std::fs::read_to_string(root().join("docs/spec-format.md")).unwrap();
    let start = doc.find("```toml\n").expect("an example") + "```toml\n".len();
    let end = start + doc[start..].find("```").unwrap();
    let text = doc[start..end].to_string();
    // Placed in specs/ so that `robot = "justin"` resolves like a real spec.
    let loaded = rns_harness::validate::load_str(&root().join("specs/doc-example.toml"), text.clone(), &[]);
    assert!(loaded.is_ok(), "{}", loaded.err().map(|e| e.to_string()).unwrap_or_default());
    let schema: serde_json::Value = serde_json::from_str(&rns_harness::spec::json_schema()).unwrap();
    let json = serde_json::to_value(toml::from_str::<toml::Value>(&text).unwrap()).unwrap();
    assert!(jsonschema::is_valid(&schema, &json));
}
