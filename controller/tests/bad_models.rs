//! Bad input: each malformed URDF or variant gives a typed error naming the
//! file and the element at fault, never a panic.

use std::path::Path;

use rns_controller::variant::VariantFile;
use rns_controller::{Model, ModelError, ModelOverrides};

const LINK: &str = r#"<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1"/>
  <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{LINK}</link>"#)
}

fn joint(name: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
  <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>"#
    )
}

/// world → base(a) → j1(b) → j2(c) → j3(d)
fn chain() -> String {
    format!(
        r#"<robot name="t"><link name="world"/>{}{}{}{}{}{}{}{}</robot>"#,
        link("a"),
        link("b"),
        link("c"),
        link("d"),
        joint("base", "world", "a"),
        joint("j1", "a", "b"),
        joint("j2", "b", "c"),
        joint("j3", "c", "d"),
    )
}

const VARIANT: &str = r#"
name = "t"
urdf = "t.urdf"
[[base]]
joint = "base"
stiffness = 100.0
damping = 1.0
[groups]
arm = ["j1", "j2"]
other = ["j3"]
"#;

fn load(urdf: &str, variant: &str) -> Result<Model, ModelError> {
    let v: VariantFile = toml::from_str(variant).expect("test variant parses");
    Model::from_strings(urdf, Path::new("t.urdf"), &v, Path::new("t.toml"), &ModelOverrides::default())
}

fn err(urdf: &str, variant: &str) -> String {
    match load(urdf, variant) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_good_chain_loads() {
    let m = load(&chain(), VARIANT).unwrap();
    assert_eq!(m.joint_names(), ["base", "j1", "j2", "j3"]);
    assert_eq!(m.group("arm").unwrap().indices, vec![1, 2]);
}

#[test]
fn urdf_that_does_not_parse() {
    let e = err("<robot name='t'><link name='a'></robot>", VARIANT);
    assert!(e.starts_with("t.urdf: not a valid URDF"), "{e}");
}

#[test]
fn variant_names_a_joint_the_urdf_lacks() {
    let e = err(&chain(), &VARIANT.replace(r#"arm = ["j1", "j2"]"#, r#"arm = ["j1", "j22"]"#));
    assert!(e.contains("t.toml") && e.contains("unknown joint `j22`") && e.contains("did you mean `j2`"), "{e}");
}

#[test]
fn kinematic_loop() {
    let urdf = chain().replace("</robot>", &format!("{}</robot>", joint("j4", "d", "b")));
    let e = err(&urdf, VARIANT);
    assert!(e.contains("t.urdf") && e.contains("loop") && e.contains("`b`"), "{e}");
}

#[test]
fn second_root() {
    let urdf = chain().replace("</robot>", &format!("{}</robot>", link("stray")));
    let e = err(&urdf, VARIANT);
    assert!(e.contains("t.urdf") && e.contains("2 roots") && e.contains("stray"), "{e}");
}

#[test]
fn inertia_not_positive_definite() {
    let urdf = chain().replacen(r#"ixx="0.1""#, r#"ixx="-0.1""#, 1);
    let e = err(&urdf, VARIANT);
    assert!(e.contains("t.urdf") && e.contains("link `a`") && e.contains("not positive definite"), "{e}");
}

#[test]
fn inertia_violating_the_triangle_inequality() {
    let urdf = chain().replacen(r#"izz="0.1""#, r#"izz="0.5""#, 1);
    let e = err(&urdf, VARIANT);
    assert!(e.contains("link `a`") && e.contains("triangle"), "{e}");
}

#[test]
fn coupling_naming_an_unknown_joint() {
    let v = format!("{VARIANT}\n[[coupling]]\njoint = \"j3\"\nsources = {{ j9 = -1.0 }}\n");
    let e = err(&chain(), &v.replace("other = [\"j3\"]", ""));
    assert!(e.contains("t.toml") && e.contains("coupling[0].sources.j9") && e.contains("unknown joint `j9`"), "{e}");
}

#[test]
fn groups_that_overlap() {
    let e = err(&chain(), &VARIANT.replace(r#"other = ["j3"]"#, r#"other = ["j3", "j2"]"#));
    assert!(e.contains("t.toml") && e.contains("j2") && e.contains("arm") && e.contains("other"), "{e}");
}

#[test]
fn group_containing_a_coupled_joint() {
    let v = format!("{}\n[[coupling]]\njoint = \"j3\"\nsources = {{ j2 = -1.0 }}\n", VARIANT);
    let e = err(&chain(), &v);
    assert!(e.contains("t.toml") && e.contains("j3"), "{e}");
}

#[test]
fn base_coordinate_that_is_not_root_most() {
    let e = err(&chain(), &VARIANT.replace("joint = \"base\"", "joint = \"j1\""));
    assert!(e.contains("base[0].joint") && e.contains("first 1 joints"), "{e}");
}

#[test]
fn unknown_override_link_and_unknown_group() {
    let v: VariantFile = toml::from_str(VARIANT).unwrap();
    let ov = ModelOverrides { unmodelled: vec!["hnad".into()], ..Default::default() };
    let e = Model::from_strings(&chain(), Path::new("t.urdf"), &v, Path::new("t.toml"), &ov).unwrap_err().to_string();
    assert!(e.contains("unmodelled") && e.contains("unknown link `hnad`"), "{e}");
    let m = load(&chain(), VARIANT).unwrap();
    let e = m.group("amr").unwrap_err().to_string();
    assert!(e.contains("unknown group `amr`") && e.contains("did you mean `arm`"), "{e}");
}

#[test]
fn missing_files_name_the_path() {
    let e = Model::load("/nonexistent/robot.toml").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/robot.toml") && e.contains("cannot read"), "{e}");
}
