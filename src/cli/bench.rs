//! `tryon` subcommands of this group.

pub fn accuracy(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("accuracy")
}

pub fn stability(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("stability")
}

pub fn all(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("all")
}
