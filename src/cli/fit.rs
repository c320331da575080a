//! `tryon` subcommands of this group.

pub fn fit(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("fit")
}
