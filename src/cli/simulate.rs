//! `tryon` subcommands of this group.

pub fn simulate(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("simulate")
}

pub fn bench_sim(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("bench_sim")
}
