//! `tryon` subcommands of this group.

pub fn render(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("render")
}

pub fn snapshot(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("snapshot")
}
