//! `tryon` subcommands of this group.

pub fn avatar(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("avatar")
}
