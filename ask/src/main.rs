//! `consim-ask --scenario NAME --method whole|every|selective --seed N --journal FILE
//! [--port P] [--delta D]`: serves the question page on 127.0.0.1 (README, "Answering
//! queries yourself").

use consim_ask::journal::{method_named, scenario_named};
use consim_ask::server::App;
use consim_ask::session::Settings;
use consim_core::learn::Method;
use consim_core::scenario::Scenario;
use std::io::Write;
use std::net::TcpListener;
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: consim-ask --journal FILE [--scenario overtaking|four_lanes|merge|intersection|roundabout] \
[--method whole|every|selective] [--seed N] [--port P (0 = any free port)] [--delta D (> 0 enables \"about equal\")]";

struct Args {
    settings: Settings,
    journal: PathBuf,
    port: u16,
}

fn parse(mut it: impl Iterator<Item = String>) -> Result<Args, String> {
    let mut settings = Settings {
        scenario: Scenario::Overtaking,
        method: Method::Every,
        seed: 1,
        delta: 0.0,
    };
    let (mut journal, mut port) = (None, 8080u16);
    while let Some(flag) = it.next() {
        if flag == "--help" || flag == "-h" {
            return Err(USAGE.to_string());
        }
        let value = it
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let bad = |what: &str| format!("{flag} {value}: {what}\n{USAGE}");
        match flag.as_str() {
            "--scenario" => {
                settings.scenario = scenario_named(&value).ok_or_else(|| bad("unknown scenario"))?
            }
            "--method" => {
                settings.method = method_named(&value).ok_or_else(|| bad("unknown method"))?
            }
            "--seed" => settings.seed = value.parse().map_err(|_| bad("not an integer"))?,
            "--port" => port = value.parse().map_err(|_| bad("not a port"))?,
            "--delta" => {
                let d: f32 = value.parse().map_err(|_| bad("not a number"))?;
                if !(d.is_finite() && d >= 0.0) {
                    return Err(bad("must be finite and ≥ 0"));
                }
                settings.delta = d;
            }
            "--journal" => journal = Some(PathBuf::from(value)),
            _ => return Err(format!("unknown flag {flag}\n{USAGE}")),
        }
    }
    let journal = journal.ok_or_else(|| format!("--journal is required\n{USAGE}"))?;
    Ok(Args {
        settings,
        journal,
        port,
    })
}

fn main() -> ExitCode {
    let args = match parse(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(m) => {
            eprintln!("consim-ask: {m}");
            return ExitCode::from(2);
        }
    };
    let mut app = match App::start(args.settings, &args.journal) {
        Ok(a) => a,
        Err(m) => {
            eprintln!("consim-ask: {m}");
            return ExitCode::FAILURE;
        }
    };
    let listener = match TcpListener::bind(("127.0.0.1", args.port)) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("consim-ask: cannot listen on 127.0.0.1:{}: {e}", args.port);
            return ExitCode::FAILURE;
        }
    };
    let port = listener.local_addr().map_or(args.port, |a| a.port());
    println!(
        "consim-ask: serving http://127.0.0.1:{port}/ ({} {}, seed {}; journal {}, {} answers replayed)",
        args.settings.scenario.name(),
        args.settings.method.name(),
        args.settings.seed,
        app.journal_path().display(),
        app.answered()
    );
    let _ = std::io::stdout().flush();
    app.serve(&listener);
    ExitCode::SUCCESS
}
