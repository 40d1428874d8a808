//! Prints the gains the rule gives a law on a built-in arm, with optional overrides:
//!
//!     cargo run --release --example gain_rule -- ur10 asmc [name=value ...]

use robofmu::control::Law;
use robofmu::control::params::builtin_arm;

fn print<const N: usize>(arm_name: &str, law: Law, overrides: &[(&str, f64)]) {
    let arm = builtin_arm::<N>(arm_name).expect("a built-in arm");
    match law.resolved_parameters(&arm, overrides) {
        Ok(list) => {
            for p in list {
                println!("{:24} {:>14.6e} {}", p.name, p.default, p.unit);
            }
        }
        Err(e) => eprintln!("rejected: {e}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arm = args.first().map_or("ur10", String::as_str);
    let law = Law::from_name(args.get(1).map_or("asmc", String::as_str)).expect("a law name");
    let overrides: Vec<(String, f64)> = args[2.min(args.len())..]
        .iter()
        .filter_map(|a| {
            a.split_once('=')
                .map(|(n, v)| (n.to_owned(), v.parse().expect("a number")))
        })
        .collect();
    let overrides: Vec<(&str, f64)> = overrides.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    match arm {
        "rr" => print::<2>(arm, law, &overrides),
        "scara" => print::<4>(arm, law, &overrides),
        _ => print::<6>(arm, law, &overrides),
    }
}
