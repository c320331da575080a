//! `tryon` subcommands of this group.

pub fn demo(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("demo")
}

pub fn sim(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("sim")
}

pub fn bench_latency(_argv: Vec<String>) -> anyhow::Result<()> {
    super::not_yet("bench_latency")
}
