//! A scenario of `src/scenarios.rs`, by its stable name, as the start values of the FMUs
//! that reproduce it (JSON on stdout): `plant` (the `<robot>_plant` parameters) and
//! `controller` (the law's overrides). Without a name, lists every name.
//!
//!     cargo run --release --example scenario_params -- rr.5_3.sinusoidal.arfbl [seed]

use std::fmt::Write as _;
use std::process::ExitCode;

use robofmu::scenarios::{self, Scenario};

fn json<const N: usize>(s: &Scenario<N>) -> String {
    let mut out = String::from("{\"name\": ");
    let _ = write!(out, "{:?}, \"law\": {:?}, \"plant\": {{", s.name(), s.law.name());
    for (k, (name, value)) in s.plant_parameters().iter().enumerate() {
        let _ = write!(out, "{}{name:?}: {value:?}", if k > 0 { ", " } else { "" });
    }
    out.push_str("}, \"controller\": {");
    for (k, (name, value)) in s.gains.iter().enumerate() {
        let _ = write!(out, "{}{name:?}: {value:?}", if k > 0 { ", " } else { "" });
    }
    out.push_str("}}");
    out
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: Option<u64> = args.get(1).and_then(|s| s.parse().ok());
    let mut all: Vec<(String, String)> = Vec::new();
    let mut push = |name: String, text: String| all.push((name, text));
    let reseed2 = |s: Scenario<2>| seed.map_or(s.clone(), |k| s.with_seed(k));
    let reseed4 = |s: Scenario<4>| seed.map_or(s.clone(), |k| s.with_seed(k));
    let reseed6 = |s: Scenario<6>| seed.map_or(s.clone(), |k| s.with_seed(k));
    for s in scenarios::table_5_3()
        .into_iter()
        .chain(scenarios::rr_findings())
        .map(reseed2)
    {
        push(s.name(), json(&s));
    }
    for s in scenarios::table_5_6().into_iter().map(reseed4) {
        push(s.name(), json(&s));
    }
    for s in scenarios::table_5_9()
        .into_iter()
        .chain(scenarios::table_5_10())
        .chain(scenarios::ur10_findings())
        .map(reseed6)
    {
        push(s.name(), json(&s));
    }
    match args.first() {
        None => {
            for (name, _) in &all {
                println!("{name}");
            }
            ExitCode::SUCCESS
        }
        Some(wanted) => match all.iter().find(|(name, _)| name == wanted) {
            Some((_, text)) => {
                println!("{text}");
                ExitCode::SUCCESS
            }
            None => {
                eprintln!("no scenario named {wanted:?} (run without arguments for the list)");
                ExitCode::FAILURE
            }
        },
    }
}
