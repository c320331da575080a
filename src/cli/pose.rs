//! `tryon` subcommands of this group.

pub fn capture(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("capture")
}

pub fn record(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("record")
}

pub fn import(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("import")
}

pub fn inspect(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("inspect")
}
