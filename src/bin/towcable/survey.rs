//! `towcable survey`: every line change of a survey planned in the current of its hour and
//! checked, the route written for the bridge.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use towcable::scene::survey::SurveySpec;
use towcable::survey::{plan_best, plan_survey, write_survey, Order, SurveyObserver, TurnLeg, TurnVerdict};

/// `towcable survey SURVEY [--out DIR]`.
#[derive(clap::Args)]
pub struct Args {
    /// Survey file (JSON), see docs/survey.md.
    survey: PathBuf,
    /// Output directory (default out/NAME-survey, NAME the survey file's).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn fail(what: &Path, e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}: {e}", what.display());
    ExitCode::from(2)
}

/// The bar, and a line per turn that is not verified.
struct Bar<'a> {
    bar: &'a crate::progress::Progress,
    quiet: bool,
}

impl SurveyObserver for Bar<'_> {
    fn turn_start(&mut self, _k: usize, _n: usize, from: &str, to: &str) {
        self.bar.set_message(format!("{from} -> {to}"));
    }
    fn turn_end(&mut self, k: usize, n: usize, turn: &TurnLeg) {
        self.bar.set_position(k as u64 + 1);
        let line = match &turn.verdict {
            TurnVerdict::Verified => None,
            TurnVerdict::NotVerified { missed } => Some(format!("NOT verified (missed {})", missed.join(", "))),
            TurnVerdict::Failed { reason } => Some(format!("FAILED: {reason}")),
        };
        if let Some(line) = line {
            eprintln!("turn {}/{n}: {line}; the rest is still planned", k + 1);
        } else if !self.quiet && turn.run_in_short_m > 0.0 {
            eprintln!("turn {}/{n}: the array became steady {:.0} m past its run-in point", k + 1, turn.run_in_short_m);
        }
    }
}

/// Runs the command.
pub fn run(a: &Args, quiet: bool) -> ExitCode {
    let survey = match SurveySpec::from_file(&a.survey) {
        Ok(s) => s,
        Err(e) => return fail(&a.survey, e),
    };
    let out = crate::out_dir(&a.out, &a.survey, "survey");
    if let Err(code) = crate::run_dir(&out, &[&a.survey], quiet) {
        return code;
    }
    // Turn plans of an earlier run would be left beside this one's.
    let turns = out.join("turns");
    if turns.is_dir() {
        if let Err(e) = std::fs::remove_dir_all(&turns) {
            return fail(&turns, e);
        }
    }
    let order = survey.given_order();
    let bar = crate::progress::Progress::new(
        quiet,
        "survey",
        "turns",
        1.0,
        "{bar:30} {pos}/{len} turns {msg} [{elapsed_precise}]",
    );
    bar.set_length(order.len() as u64 - 1);
    crate::catch_interrupts();
    let interrupted = || crate::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst);
    let outcome = match survey.order {
        Order::Given => plan_survey(&survey, &order, &mut Bar { bar: &bar, quiet }, &interrupted),
        Order::Best => {
            if !quiet {
                eprintln!("best order: turn times planned in still water, then the order chosen on them planned in the tide (and the given order, if it differs)");
            }
            plan_best(&survey, &mut Bar { bar: &bar, quiet }, &interrupted)
        }
    };
    bar.finish();
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => return fail(&a.survey, e),
    };
    if let Err(e) = write_survey(&out, &survey, &outcome) {
        return crate::io_fail(e);
    }
    let verified = outcome.turns.iter().filter(|t| t.verdict == TurnVerdict::Verified).count();
    if let (Some(s), false) = (&outcome.search, quiet) {
        eprintln!(
            "best order: {}; line changes {:.0} s on the still-water table (given {:.0} s, lower bound {:.0} s, gap {:.1} %); kept {}",
            outcome.lines.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(" "),
            s.choice.estimated_turn_s,
            s.choice.given_estimated_turn_s,
            s.choice.lower_bound_turn_s,
            100.0 * s.choice.gap(),
            s.kept
        );
    }
    if !quiet || !outcome.verified() {
        eprintln!(
            "{}: {} lines, {verified} of {} turns verified; {:.2} h in all ({:.2} h on the lines, {:.2} h in the turns) -> {}",
            if outcome.verified() { "survey planned" } else { "survey NOT verified" },
            outcome.lines.len(),
            outcome.turns.len(),
            outcome.total_s() / 3600.0,
            outcome.line_time_s() / 3600.0,
            outcome.turn_time_s() / 3600.0,
            out.display()
        );
    }
    if outcome.interrupted {
        eprintln!(
            "interrupted: kept the {} lines and {} turns planned in {}",
            outcome.lines.len(),
            outcome.turns.len(),
            out.display()
        );
        return ExitCode::from(130);
    }
    if outcome.verified() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
