//! The bad-model corpus: malformed URDFs and variants, each a case with
//! its name, built from one good chain. Shared by the corpus test
//! (`bad_models.rs`) and the fuzzer (`cargo xtask fuzz`, which mutates these
//! cases), so the list lives in one place.
#![allow(dead_code)]

use rns_controller::ModelOverrides;

const INERTIAL: &str = r#"<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

pub fn link(name: &str) -> String {
    format!("  <link name=\"{name}\">\n    {INERTIAL}\n  </link>\n")
}

pub fn link_with(name: &str, mass: &str, i: [&str; 3]) -> String {
    format!(
        "  <link name=\"{name}\">\n    <inertial><mass value=\"{mass}\"/>\n    <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/></inertial>\n  </link>\n",
        i[0], i[1], i[2]
    )
}

pub fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        "  <joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\n    <origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/></joint>\n"
    )
}

pub fn robot(body: &str) -> String {
    format!("<robot name=\"t\">\n  <link name=\"world\"/>\n{body}</robot>\n")
}

/// The links a, b, c, d.
fn links() -> String {
    ["a", "b", "c", "d"].map(link).concat()
}

/// a → j1(b) → j2(c) → j3(d)
fn arm_joints() -> String {
    [("j1", "a", "b"), ("j2", "b", "c"), ("j3", "c", "d")].map(|(j, p, c)| joint(j, "revolute", p, c)).concat()
}

/// world → base(a) → j1(b) → j2(c) → j3(d)
pub fn chain() -> String {
    chain_of(&links())
}

/// The chain with these four links (a, b, c, d).
pub fn chain_of(links: &str) -> String {
    robot(&format!("{links}{}{}", joint("base", "revolute", "world", "a"), arm_joints()))
}

pub const VARIANT: &str = r#"name = "t"
urdf = "t.urdf"
[[base]]
joint = "base"
stiffness = 100.0
damping = 1.0
[groups]
arm = ["j1", "j2"]
other = ["j3"]
"#;

/// A URDF without base joints: root `a` → j1(b) → j2(c) → j3(d).
pub fn floating_chain() -> String {
    format!("<robot name=\"t\">\n{}{}</robot>\n", links(), arm_joints())
}

pub const DECLARED: &str = r#"name = "t"
urdf = "t.urdf"
[[base]]
joint = "roll"
type = "revolute"
axis = [1.0, 0.0, 0.0]
pivot = [0.0, 0.0, -0.5]
stiffness = 100.0
damping = 1.0
[[base]]
joint = "pitch"
type = "revolute"
axis = [0.0, 1.0, 0.0]
stiffness = 100.0
damping = 1.0
[groups]
arm = ["j1", "j2", "j3"]
"#;

/// (name, URDF, variant, overrides) of every bad-input case.
pub fn corpus() -> Vec<Case> {
    let mut cases = urdf_cases();
    cases.extend(variant_cases());
    cases
}

pub type Case = (&'static str, String, String, ModelOverrides);

/// Cases whose fault is in the URDF.
pub fn urdf_cases() -> Vec<Case> {
    let none = ModelOverrides::default;
    vec![
        ("xml_syntax", "<robot name='t'>\n<link name='a'>\n</robot>\n".into(), VARIANT.into(), none()),
        ("no_links", "<robot name='t'>\n</robot>\n".into(), VARIANT.into(), none()),
        (
            "attributes_all_at_once",
            chain()
                .replacen(r#"<link name="b">"#, "<link>", 1)
                .replacen(r#"type="revolute""#, "", 1)
                .replacen(r#"izz="0.1""#, "", 1)
                .replacen(r#"<mass value="1"/>"#, r#"<mass value="one"/>"#, 1)
                .replacen(r#"xyz="0 0 0.1""#, r#"xyz="0 0.1""#, 2),
            VARIANT.into(),
            none(),
        ),
        (
            "structure_all_at_once",
            chain().replace("</robot>", &format!("{}{}</robot>", link("a"), joint("j1", "revolute", "d", "nowhere"))),
            VARIANT.into(),
            none(),
        ),
        (
            "kinematic_loop",
            chain().replace("</robot>", &format!("{}</robot>", joint("j4", "revolute", "d", "b"))),
            VARIANT.into(),
            none(),
        ),
        ("second_root", chain().replace("</robot>", &format!("{}</robot>", link("stray"))), VARIANT.into(), none()),
        // Every number urdf-rs reads is finite and within ±1e9 (SI units); limits may be ±inf.
        (
            "urdf_numbers_not_finite_or_beyond_range",
            chain()
                .replacen(r#"<mass value="1"/>"#, r#"<mass value="nan"/>"#, 1)
                .replacen(r#"ixx="0.1""#, r#"ixx="1e300""#, 2)
                .replacen(r#"xyz="0 0 0.1""#, r#"xyz="0 0 1e10""#, 1)
                .replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 inf 0"/>"#, 1)
                .replacen(r#"lower="-1""#, r#"lower="nan""#, 1)
                .replacen(r#"upper="1""#, r#"upper="inf""#, 1),
            VARIANT.into(),
            none(),
        ),
        // Found by `cargo xtask fuzz`: urdf-rs's own errors, unlocated before.
        (
            "elements_given_twice",
            chain()
                .replacen(
                    r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
                    r#"<origin xyz="0 0 0.1" rpy="0 0 0"/><origin xyz="0 0 0.2"/>"#,
                    1,
                )
                .replacen(r#"<mass value="1"/>"#, r#"<mass value="1"/><mass value="2"/>"#, 1),
            VARIANT.into(),
            none(),
        ),
        (
            "joint_inside_a_joint",
            chain().replacen(
                "</joint>",
                "<joint name=\"x\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint></joint>",
                1,
            ),
            VARIANT.into(),
            none(),
        ),
        (
            "no_root",
            chain().replace("</robot>", &format!("{}</robot>", joint("j4", "revolute", "d", "world"))),
            VARIANT.into(),
            none(),
        ),
        (
            "inertias_all_at_once",
            chain_of(
                &[
                    link_with("a", "1", ["-0.1", "0.1", "0.1"]),
                    link_with("b", "1", ["0.1", "0.1", "0.5"]),
                    link_with("c", "0", ["0.1", "0.1", "0.1"]),
                    link_with("d", "-2", ["0.1", "0.1", "0.1"]),
                ]
                .concat(),
            ),
            VARIANT.into(),
            none(),
        ),
        (
            "point_mass_alone_on_a_moving_joint",
            chain().replacen(
                r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
                r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
                4,
            ),
            VARIANT.into(),
            none(),
        ),
        (
            "roundoff_beyond_tolerance",
            chain_of(&[link("a"), link("b"), link("c"), link_with("d", "1", ["0.1", "0.1", "-0.001"])].concat()),
            VARIANT.into(),
            none(),
        ),
    ]
}

/// A hand: `f2` mimics `f1j` × 0.5.
pub fn mimic_hand() -> String {
    robot(&format!(
        "{}{}{}{}{}\
  <joint name=\"f2\" type=\"revolute\"><parent link=\"f1\"/><child link=\"f2\"/><axis xyz=\"0 1 0\"/>\n\
    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/><mimic joint=\"f1j\" multiplier=\"0.5\"/></joint>\n",
        link("a"),
        link("f1"),
        link("f2"),
        joint("base", "revolute", "world", "a"),
        joint("f1j", "revolute", "a", "f1"),
    ))
}

pub const MIMIC_VARIANT: &str =
    "name = \"t\"\nurdf = \"t.urdf\"\n[[base]]\njoint = \"base\"\nstiffness = 1.0\ndamping = 0.0\n";

/// Cases whose fault is in the variant (or the overrides).
pub fn variant_cases() -> Vec<Case> {
    let none = ModelOverrides::default;
    let mimic_hand = mimic_hand();
    let mimic_variant = MIMIC_VARIANT;
    vec![
        (
            "variant_semantics_all_at_once",
            chain(),
            VARIANT.replace("stiffness = 100.0", "stiffness = -1.0").replace(r#"other = ["j3"]"#, "other = [\"j3\", \"j2\", \"j33\"]")
                + "[poses.p]\nunit = \"deg\"\njoints = { j9 = 1.0 }\n",
            none(),
        ),
        (
            "variant_non_finite_numbers",
            chain(),
            VARIANT.replacen("urdf = \"t.urdf\"\n", "urdf = \"t.urdf\"\ngravity = [0.0, 0.0, nan]\n", 1).replacen("damping = 1.0", "damping = 1.0\nrest = nan", 1)
                + "[poses.p]\nunit = \"deg\"\njoints = { j1 = inf }\n",
            none(),
        ),
        ("base_not_root_most", chain(), VARIANT.replace("joint = \"base\"", "joint = \"j1\""), none()),
        ("pose_written_as_a_joint_table", chain(), VARIANT.to_string() + "[poses.p]\nj1 = 0.3\n", none()),
        (
            "repair_inertia_names_no_link",
            chain(),
            VARIANT.replacen("urdf = \"t.urdf\"\n", "urdf = \"t.urdf\"\nrepair_inertia = [\"dd\", \"*_foot\"]\n", 1),
            none(),
        ),
        ("variant_parse_error", chain(), VARIANT.replace("damping = 1.0", "damping = 1.0\nspring = 3.0"), none()),
        (
            "declared_base_errors",
            floating_chain(),
            DECLARED
                .replacen("joint = \"roll\"\ntype = \"revolute\"\naxis = [1.0, 0.0, 0.0]", "joint = \"j11\"", 1)
                .replace("axis = [0.0, 1.0, 0.0]", "axis = [0.0, 0.0, 0.0]")
                + "[[base]]\njoint = \"yaw\"\ntype = \"revolute\"\nstiffness = 1.0\ndamping = 0.0\n",
            none(),
        ),
        (
            "declared_base_after_a_urdf_one",
            chain(),
            VARIANT.replace("[groups]", "[[base]]\njoint = \"z\"\ntype = \"prismatic\"\naxis = [0.0, 0.0, 1.0]\nstiffness = 0.0\ndamping = 0.0\n[groups]"),
            none(),
        ),
        (
            "lock_errors",
            chain(),
            VARIANT.replace(r#"other = ["j3"]"#, "").replace("[[base]]", "lock = [\"*wheel*\", \"j33\", \"bas?\"]\n[[base]]"),
            none(),
        ),
        (
            "lock_values_out_of_limits_and_conflicting",
            chain(),
            VARIANT.replace(r#"other = ["j3"]"#, "").replace("[[base]]", "lock = { j3 = 2.0, \"j*\" = 0.5, \"*2\" = 0.1 }\n[[base]]"),
            none(),
        ),
        ("lock_a_mimic_source_alone", mimic_hand.clone(), mimic_variant.replace("[[base]]", "lock = [\"f1j\"]\n[[base]]"), none()),
        ("lock_a_mimic_alone", mimic_hand.clone(), mimic_variant.replace("[[base]]", "lock = [\"f2\"]\n[[base]]"), none()),
        ("mimic_of_an_unknown_joint", mimic_hand.replace("mimic joint=\"f1j\"", "mimic joint=\"f1\""), mimic_variant.into(), none()),
        (
            "coupling_contradicting_a_mimic",
            mimic_hand.clone(),
            format!("{mimic_variant}[[coupling]]\njoint = \"f2\"\nsources = {{ f1j = -1.0 }}\n"),
            none(),
        ),
        (
            "coupling_errors",
            chain(),
            VARIANT.replace(r#"other = ["j3"]"#, "")
                + "[[coupling]]\njoint = \"j3\"\ncable = { stiffness = 0.0, damping = -1.0 }\n\
                   [[coupling]]\njoint = \"j2\"\nsources = { j9 = -1.0, j2 = 1.0 }\n",
            none(),
        ),
        ("unsupported_joint_type", chain().replacen(r#"name="j3" type="revolute""#, r#"name="j3" type="planar""#, 1), VARIANT.replace(r#"other = ["j3"]"#, ""), none()),
        (
            "overrides",
            chain(),
            VARIANT.into(),
            ModelOverrides {
                unmodelled: vec!["hnad".into()],
                payloads: vec![rns_controller::model::Payload { link: "d".into(), mass: -1.0, com: [0.0; 3], inertia: [0.0; 3] }],
                ..Default::default()
            },
        ),
    ]
}
