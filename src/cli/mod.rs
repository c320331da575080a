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
pub fn parse<P: clap::Parser>(argv: Vec<String>) -> anyhow::Result<P> {
    fn negatives(cmd: clap::Command) -> clap::Command {
        cmd.mut_args(|a| a.allow_negative_numbers(true))
            .mut_subcommands(negatives)
    }
    let mut m = negatives(P::command()).try_get_matches_from(argv)?;
    Ok(P::from_arg_matches_mut(&mut m)?)
}

/// A clap value parser for a count-like flag: a whole number in `LO..=HI`. A value beyond
/// the bound is refused with the bound named, never clamped into a long run.
pub fn count<T: TryFrom<u64>, const LO: u64, const HI: u64>(s: &str) -> Result<T, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number in {LO}..={HI}"))?;
    if !(LO..=HI).contains(&v) {
        return Err(format!("{v} is outside {LO}..={HI}"));
    }
    T::try_from(v).map_err(|_| format!("{v} does not fit this flag's type"))
}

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
