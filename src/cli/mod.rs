//! Command-line entry points, one file per group of subcommands. Each takes the full argv
//! (argv[0] = "tryon <command>") and parses its own flags with clap.

pub mod avatar;
pub mod bench;
pub mod demo;
pub mod fit;
pub mod pose;
pub mod render;
pub mod simulate;

/// Parse a clap parser from argv, turning clap's error into an anyhow error that
/// `main` prints (help and version included).
pub fn parse<P: clap::Parser>(argv: Vec<String>) -> anyhow::Result<P> {
    P::try_parse_from(argv).map_err(anyhow::Error::from)
}
