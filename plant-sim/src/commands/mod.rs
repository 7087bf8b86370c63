//! The `sms-sim` subcommands, one per file: `run` and `compare` (scenario runs and their
//! outputs), `gain-sweep` (one scenario under the per-tick and two-rate laws), `dynamics` and `care` (JSON filters on stdin), `view` (one HTML page of a run, two runs or a
//! rehearsal). `main.rs` only parses the flags and
//! maps these results to exit statuses.

pub mod care;
pub mod compare;
pub mod dynamics;
pub mod gain_sweep;
pub mod mc;
pub mod run;
pub mod view;
pub mod view_campaign;

/// Why a command did not finish: bad input (nothing written, exit status 2) or a failure after
/// the run started (what was computed is written, exit status 1).
#[derive(Clone, Debug, PartialEq)]
pub enum CmdError {
    Input(String),
    Failed(String),
}

impl CmdError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CmdError::Input(_) => 2,
            CmdError::Failed(_) => 1,
        }
    }
    pub fn message(&self) -> &str {
        match self {
            CmdError::Input(m) | CmdError::Failed(m) => m,
        }
    }
}

/// A multi-line parser message (TOML's caret diagram) as one line: the diagram's lines dropped,
/// the others joined.
fn one_line(msg: &str) -> String {
    let diagram = |l: &str| {
        let t = l.trim_start();
        t.starts_with('|')
            || t.split_once('|').is_some_and(|(n, _)| {
                !n.trim().is_empty() && n.trim().chars().all(|c| c.is_ascii_digit())
            })
    };
    msg.lines()
        .filter(|l| !l.trim().is_empty() && !diagram(l))
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_messages_become_one_line() {
        let m = "f.toml: TOML parse error at line 20, column 1\n   |\n20 | t_final = 10.0\n   | ^^^^^^^\nunknown field `t_final`\n";
        assert_eq!(
            one_line(m),
            "f.toml: TOML parse error at line 20, column 1: unknown field `t_final`"
        );
        assert_eq!(one_line("a: b"), "a: b");
    }
}
