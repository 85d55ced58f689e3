//! The configuration examples in docs/config.md parse with the real config types, so the
//! documentation cannot drift from the code.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use teleecho_master::cli::MasterFile;
use teleecho_slave::cli::SlaveFile;

fn toml_blocks() -> Vec<String> {
    let doc = include_str!("../../../docs/config.md");
    doc.split("```toml\n")
        .skip(1)
        .map(|rest| rest.split("```").next().expect("closed block").to_owned())
        .collect()
}

#[test]
fn documented_examples_parse() {
    let blocks = toml_blocks();
    assert_eq!(blocks.len(), 2, "docs/config.md has one example per binary");
    let slave: SlaveFile = toml::from_str(&blocks[0]).expect("slave example parses");
    assert_eq!(slave.force_cap_n, Some(15.0));
    assert_eq!(slave.listen, Some("0.0.0.0:4433".parse().expect("addr")));
    let master: MasterFile = toml::from_str(&blocks[1]).expect("master example parses");
    assert_eq!(master.identity.as_deref(), Some("console"));
    assert_eq!(master.approval_validity_s, Some(10.0));
}

#[test]
fn unknown_keys_are_refused() {
    assert!(toml::from_str::<MasterFile>("identiy = \"console\"\n").is_err());
    assert!(toml::from_str::<SlaveFile>("force_cap = 5.0\n").is_err());
}
