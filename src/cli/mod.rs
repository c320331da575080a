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
/// `main` prints (help and version included). Every option takes negative numbers as
/// values, so `--frames -3` is refused by the flag's own bound ("-3 is not a whole
/// number in 1..=N") rather than as an unknown argument `-3`.
/// Prints one item per line on stdout, stopping quietly where the reader went away
/// (`tryon ... --list | head`), as a list command should.
pub fn print_lines<T: std::fmt::Display>(items: impl IntoIterator<Item = T>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    for it in items {
        if writeln!(out, "{it}").is_err() {
            return;
        }
    }
    let _ = out.flush();
}

pub fn parse<P: clap::Parser>(argv: Vec<String>) -> anyhow::Result<P> {
    fn negatives(cmd: clap::Command) -> clap::Command {
        cmd.mut_args(|a| a.allow_negative_numbers(true))
            .mut_subcommands(negatives)
    }
    let mut m = negatives(P::command()).try_get_matches_from(argv)?;
    Ok(P::from_arg_matches_mut(&mut m)?)
}

/// The count-flag parser (in `process::spec`, whose process flags use it too).
pub use crate::process::spec::count;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_count_beyond_its_bound_or_negative_is_refused_naming_the_bound() {
        assert_eq!(count::<usize, 1, 10>("10"), Ok(10));
        let e = count::<usize, 1, 10>("11").unwrap_err();
        assert!(e.contains("1..=10"), "{e}");
        let e = count::<u32, 1, 10>("-3").unwrap_err();
        assert!(e.contains("`-3`") && e.contains("1..=10"), "{e}");
        assert!(count::<u64, 0, 10>("1.5").is_err());
    }
}
