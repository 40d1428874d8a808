//! The thesis' qualitative findings of chapter 5 (restated in chapter 6) as data: each one
//! once, with the table, the rows and the laws it compares and the rule that decides it.
//! The same rule judges the thesis' own printed table ([`thesis_value`]) and our runs, so a
//! finding that the thesis' table itself contradicts is found by code, not by a reader.
//!
//! `examples/thesis_tables.rs` prints every finding with its verdicts into
//! docs/thesis_tables.md; the rules are unit-tested below.

use crate::control::Law;
use crate::scenarios::{
    DISTURBANCE_ROWS, TABLE_5_3_LAWS, TABLE_5_3_THESIS, TABLE_5_6_LAWS, TABLE_5_6_THESIS, TABLE_5_9_EPSILONS,
    TABLE_5_9_LAWS, TABLE_5_9_THESIS, TABLE_5_10_LAWS, TABLE_5_10_THESIS,
};

/// What a finding says about the RMSE cells of its rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Claim {
    /// In every row, each of `laws` is below each of `than` by at least the relative
    /// `margin` (0: just below; 0.35: at least 35 % lower).
    Lower {
        laws: &'static [Law],
        than: &'static [Law],
        margin: f64,
    },
    /// In every row, the lowest of `among` is one of `laws`.
    Lowest {
        laws: &'static [Law],
        among: &'static [Law],
    },
    /// In every row, the highest of `among` is one of `laws`.
    Highest {
        laws: &'static [Law],
        among: &'static [Law],
    },
    /// For each of `laws`, the last row's value is above the first row's (a trend over
    /// rows ordered by a parameter: "RMSE grows with ε").
    Grows { laws: &'static [Law] },
    /// For each of `laws`, max/min − 1 over the rows is at most `tolerance` ("stable").
    Flat { laws: &'static [Law], tolerance: f64 },
    /// In every row, max/min − 1 over `laws` is at most `tolerance` ("the same RMSE").
    Equal { laws: &'static [Law], tolerance: f64 },
}

/// One finding: where the thesis states it, what it says, and how it is decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Finding {
    /// The thesis table the finding reads ("5.3", "5.6", "5.9", "5.10").
    pub table: &'static str,
    /// The finding in the thesis' words (shortened), with its section.
    pub statement: &'static str,
    /// The rows compared, as the tables name them.
    pub rows: &'static [&'static str],
    pub claim: Claim,
}

/// The rows of tables 5.3, 5.6 and 5.10.
pub const ALL_DISTURBANCES: &[&str] = &["No Error", "Constant Error", "Time-varying Error"];
/// The disturbed rows.
pub const DISTURBED: &[&str] = &["Constant Error", "Time-varying Error"];
/// The rows of table 5.9, in the order of [`TABLE_5_9_EPSILONS`].
pub const EPSILON_ROWS: &[&str] = &["ε = 0.5", "ε = 1", "ε = 3", "ε = 5"];

const ADAPTIVE: &[Law] = &[Law::Arfbl, Law::Marfbl];
const ROBUST_FBL: &[Law] = &[Law::Rfbl, Law::Arfbl, Law::Marfbl];
const SLIDING: &[Law] = &[Law::Smc, Law::Asmc];

/// Every finding, in the order of the thesis.
pub const FINDINGS: &[Finding] = &[
    Finding {
        table: "5.3",
        statement: "ARFBL and MARFBL exhibit the lowest RMSE values in every scenario (§5.1, RR)",
        rows: ALL_DISTURBANCES,
        claim: Claim::Lowest {
            laws: ADAPTIVE,
            among: &TABLE_5_3_LAWS,
        },
    },
    Finding {
        table: "5.3",
        statement: "the robust feedback linearization laws track better than FBL in every scenario (§5.1's ranking, table 5.3, RR)",
        rows: ALL_DISTURBANCES,
        claim: Claim::Lower {
            laws: ROBUST_FBL,
            than: &[Law::Fbl],
            margin: 0.0,
        },
    },
    Finding {
        table: "5.3",
        statement: "SMC and ASMC exhibit higher RMSE values than ARFBL and MARFBL across all scenarios (§5.1, RR)",
        rows: ALL_DISTURBANCES,
        claim: Claim::Lower {
            laws: ADAPTIVE,
            than: SLIDING,
            margin: 0.0,
        },
    },
    Finding {
        table: "5.3",
        statement: "ASMC displays the highest RMSE in the case of Constant Error (§5.1, RR)",
        rows: &["Constant Error"],
        claim: Claim::Highest {
            laws: &[Law::Asmc],
            among: &TABLE_5_3_LAWS,
        },
    },
    Finding {
        table: "5.6",
        statement: "the RMSE values of all four FBL laws exhibit a notable degree of similarity (§5.2, SCARA; read: within 1 %)",
        rows: ALL_DISTURBANCES,
        claim: Claim::Equal {
            laws: &TABLE_5_6_LAWS,
            tolerance: 0.01,
        },
    },
    Finding {
        table: "5.9",
        statement: "as ε increases, the RMSE values rise across all controllers (§5.3, UR10)",
        rows: EPSILON_ROWS,
        claim: Claim::Grows { laws: &TABLE_5_9_LAWS },
    },
    Finding {
        table: "5.9",
        statement: "ASMC consistently exhibits the highest RMSE across all ε values (§5.3, UR10)",
        rows: EPSILON_ROWS,
        claim: Claim::Highest {
            laws: &[Law::Asmc],
            among: &TABLE_5_9_LAWS,
        },
    },
    Finding {
        table: "5.9",
        statement: "RFBL maintains stable RMSE values irrespective of ε (§5.3, UR10; read: within 1 %)",
        rows: EPSILON_ROWS,
        claim: Claim::Flat {
            laws: &[Law::Rfbl],
            tolerance: 0.01,
        },
    },
    Finding {
        table: "5.9",
        statement: "SMC-ERL has the best RMSE even if ε increases (§5.3, UR10)",
        rows: EPSILON_ROWS,
        claim: Claim::Lowest {
            laws: &[Law::SmcErl],
            among: &TABLE_5_9_LAWS,
        },
    },
    Finding {
        table: "5.10",
        statement: "without external disturbance SMC-ERL has the minimal RMSE among all controllers (§5.3, UR10)",
        rows: &["No Error"],
        claim: Claim::Lowest {
            laws: &[Law::SmcErl],
            among: &TABLE_5_10_LAWS,
        },
    },
    Finding {
        table: "5.10",
        statement: "with a disturbance RFBL is the most resilient: minimal tracking error (§5.3, UR10)",
        rows: DISTURBED,
        claim: Claim::Lowest {
            laws: &[Law::Rfbl],
            among: &TABLE_5_10_LAWS,
        },
    },
    Finding {
        table: "5.10",
        statement: "ASMC exhibits higher RMSE values in all scenarios (§5.3, UR10)",
        rows: ALL_DISTURBANCES,
        claim: Claim::Highest {
            laws: &[Law::Asmc],
            among: &TABLE_5_10_LAWS,
        },
    },
];

/// The verdict of one finding on one set of cells.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    Holds,
    /// The rule fails; the rows (or, for [`Claim::Grows`] and [`Claim::Flat`], the laws)
    /// where it does, each with a short reason.
    Fails(Vec<String>),
    /// A cell the rule needs has no finite value.
    Missing(String),
}

impl Verdict {
    pub fn holds(&self) -> bool {
        matches!(self, Verdict::Holds)
    }
}

/// The short label of a law in tables and verdicts ("SMC-ERL").
pub fn label(law: Law) -> &'static str {
    match law {
        Law::Fbl => "FBL",
        Law::Rfbl => "RFBL",
        Law::Arfbl => "ARFBL",
        Law::Marfbl => "MARFBL",
        Law::Smc => "SMC",
        Law::Asmc => "ASMC",
        Law::SmcErl => "SMC-ERL",
        Law::SmcMerl => "SMC-MERL",
        Law::InverseDynamics => "ID",
    }
}

fn labels(laws: &[Law]) -> String {
    let names: Vec<&str> = laws.iter().map(|l| label(*l)).collect();
    match names.len() {
        0 => String::new(),
        1 => names[0].to_owned(),
        n => format!("{} and {}", names[..n - 1].join(", "), names[n - 1]),
    }
}

impl Claim {
    /// The rule in words, as the document prints it.
    pub fn describe(&self) -> String {
        match *self {
            Claim::Lower { laws, than, margin } if margin > 0.0 => format!(
                "in every row, each of {} at least {} % below each of {}",
                labels(laws),
                100.0 * margin,
                labels(than)
            ),
            Claim::Lower { laws, than, .. } => {
                format!("in every row, each of {} below each of {}", labels(laws), labels(than))
            }
            Claim::Lowest { laws, among } => {
                format!("in every row, the lowest of {} is {}", labels(among), labels_or(laws))
            }
            Claim::Highest { laws, among } => {
                format!("in every row, the highest of {} is {}", labels(among), labels_or(laws))
            }
            Claim::Grows { laws } => format!("for each of {}, the last row above the first", labels(laws)),
            Claim::Flat { laws, tolerance } => format!(
                "for each of {}, max/min − 1 over the rows ≤ {} %",
                labels(laws),
                100.0 * tolerance
            ),
            Claim::Equal { laws, tolerance } => format!(
                "in every row, max/min − 1 over {} ≤ {} %",
                labels(laws),
                100.0 * tolerance
            ),
        }
    }

    /// The laws whose cells the rule reads.
    pub fn laws(&self) -> Vec<Law> {
        let mut laws: Vec<Law> = match *self {
            Claim::Lower { laws, than, .. } => laws.iter().chain(than).copied().collect(),
            Claim::Lowest { laws, among } | Claim::Highest { laws, among } => {
                among.iter().chain(laws).copied().collect()
            }
            Claim::Grows { laws } | Claim::Flat { laws, .. } | Claim::Equal { laws, .. } => laws.to_vec(),
        };
        let mut seen = Vec::new();
        laws.retain(|l| {
            let new = !seen.contains(l);
            seen.push(*l);
            new
        });
        laws
    }
}

fn labels_or(laws: &[Law]) -> String {
    let names: Vec<&str> = laws.iter().map(|l| label(*l)).collect();
    names.join(" or ")
}

/// Judges `finding` on the cells `value(row, law)` (an RMSE; `None` or non-finite: missing).
pub fn judge(finding: &Finding, value: impl Fn(&str, Law) -> Option<f64>) -> Verdict {
    let get = |row: &str, law: Law| value(row, law).filter(|v| v.is_finite());
    let mut missing = Vec::new();
    for row in finding.rows {
        for law in finding.claim.laws() {
            if get(row, law).is_none() {
                missing.push(format!("{row}: {}", label(law)));
            }
        }
    }
    if !missing.is_empty() {
        return Verdict::Missing(missing.join(", "));
    }
    let cell = |row: &str, law: Law| get(row, law).unwrap_or(f64::NAN);
    let extreme = |row: &str, among: &[Law], highest: bool| -> Law {
        let mut pick = among[0];
        for &law in &among[1..] {
            let (v, p) = (cell(row, law), cell(row, pick));
            if (highest && v > p) || (!highest && v < p) {
                pick = law;
            }
        }
        pick
    };
    let mut failures = Vec::new();
    match finding.claim {
        Claim::Lower { laws, than, margin } => {
            for row in finding.rows {
                for &a in laws {
                    for &b in than {
                        let (va, vb) = (cell(row, a), cell(row, b));
                        if va > (1.0 - margin) * vb || (margin == 0.0 && va >= vb) {
                            failures.push(format!(
                                "{row}: {} {} vs {} {} ({:+.1} %)",
                                label(a),
                                short(va),
                                label(b),
                                short(vb),
                                100.0 * (va / vb - 1.0)
                            ));
                        }
                    }
                }
            }
        }
        Claim::Lowest { laws, among } | Claim::Highest { laws, among } => {
            let highest = matches!(finding.claim, Claim::Highest { .. });
            for row in finding.rows {
                let pick = extreme(row, among, highest);
                if !laws.contains(&pick) {
                    failures.push(format!(
                        "{row}: {} {} is {}",
                        label(pick),
                        short(cell(row, pick)),
                        if highest { "highest" } else { "lowest" }
                    ));
                }
            }
        }
        Claim::Grows { laws } => {
            let (first, last) = (finding.rows[0], finding.rows[finding.rows.len() - 1]);
            for &law in laws {
                let (a, b) = (cell(first, law), cell(last, law));
                if b <= a {
                    failures.push(format!("{}: {} → {}", label(law), short(a), short(b)));
                }
            }
        }
        Claim::Flat { laws, tolerance } => {
            for &law in laws {
                let values: Vec<f64> = finding.rows.iter().map(|r| cell(r, law)).collect();
                let spread = spread(&values);
                if spread > tolerance {
                    failures.push(format!("{}: spread {:.1} %", label(law), 100.0 * spread));
                }
            }
        }
        Claim::Equal { laws, tolerance } => {
            for row in finding.rows {
                let values: Vec<f64> = laws.iter().map(|l| cell(row, *l)).collect();
                let spread = spread(&values);
                if spread > tolerance {
                    failures.push(format!("{row}: spread {:.1} %", 100.0 * spread));
                }
            }
        }
    }
    if failures.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails(failures)
    }
}

/// max/min − 1 of positive values.
fn spread(values: &[f64]) -> f64 {
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    hi / lo - 1.0
}

/// Four significant digits, as the thesis prints its RMSE.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

/// The RMSE the thesis prints in `table` for `row` and `law` (None: not in that table).
pub fn thesis_value(table: &str, row: &str, law: Law) -> Option<f64> {
    let disturbance = || DISTURBANCE_ROWS.iter().position(|(_, r)| *r == row);
    let column = |laws: &[Law]| laws.iter().position(|l| *l == law);
    match table {
        "5.3" => Some(TABLE_5_3_THESIS[disturbance()?][column(&TABLE_5_3_LAWS)?]),
        "5.6" => Some(TABLE_5_6_THESIS[disturbance()?][column(&TABLE_5_6_LAWS)?]),
        "5.10" => Some(TABLE_5_10_THESIS[disturbance()?][column(&TABLE_5_10_LAWS)?]),
        "5.9" => {
            let r = EPSILON_ROWS.iter().position(|r| *r == row)?;
            Some(TABLE_5_9_THESIS[r][column(&TABLE_5_9_LAWS)?])
        }
        _ => None,
    }
}

// The row names here and in src/scenarios.rs must agree.
const _: () = assert!(EPSILON_ROWS.len() == TABLE_5_9_EPSILONS.len());

#[cfg(test)]
mod tests {
    use super::*;

    fn from_table(rows: &[(&'static str, &[(Law, f64)])]) -> impl Fn(&str, Law) -> Option<f64> {
        let rows: Vec<(&'static str, Vec<(Law, f64)>)> = rows.iter().map(|(r, c)| (*r, c.to_vec())).collect();
        move |row, law| {
            rows.iter()
                .find(|(r, _)| *r == row)
                .and_then(|(_, cells)| cells.iter().find(|(l, _)| *l == law).map(|(_, v)| *v))
        }
    }

    fn finding(rows: &'static [&'static str], claim: Claim) -> Finding {
        Finding {
            table: "test",
            statement: "",
            rows,
            claim,
        }
    }

    #[test]
    fn epsilon_rows_name_the_scenarios_rows() {
        for (row, e) in EPSILON_ROWS.iter().zip(TABLE_5_9_EPSILONS) {
            assert_eq!(*row, format!("ε = {e}"));
        }
        for (row, (_, name)) in ALL_DISTURBANCES.iter().zip(DISTURBANCE_ROWS) {
            assert_eq!(*row, name);
        }
    }

    #[test]
    fn a_comparison_with_the_wrong_law_fails() {
        // The old check compared SMC with the best robust law (RFBL here), not with ARFBL and
        // MARFBL, which the finding names: these cells have SMC below both adaptive laws.
        let cells = from_table(&[(
            "Constant Error",
            &[
                (Law::Rfbl, 0.010),
                (Law::Arfbl, 0.030),
                (Law::Marfbl, 0.031),
                (Law::Smc, 0.020),
                (Law::Asmc, 0.040),
            ],
        )]);
        let f = finding(
            &["Constant Error"],
            Claim::Lower {
                laws: ADAPTIVE,
                than: SLIDING,
                margin: 0.0,
            },
        );
        let Verdict::Fails(rows) = judge(&f, &cells) else {
            panic!("must fail")
        };
        assert_eq!(rows.len(), 2, "{rows:?}"); // ARFBL and MARFBL vs SMC
        assert!(rows.iter().all(|r| r.contains("vs SMC")), "{rows:?}");
        let against_rfbl = finding(
            &["Constant Error"],
            Claim::Lower {
                laws: &[Law::Rfbl],
                than: SLIDING,
                margin: 0.0,
            },
        );
        assert!(judge(&against_rfbl, &cells).holds());
    }

    #[test]
    fn lower_with_a_margin_needs_the_margin() {
        let cells = from_table(&[("r", &[(Law::Fbl, 1.0), (Law::Rfbl, 0.66)])]);
        let by = |margin| {
            finding(
                &["r"],
                Claim::Lower {
                    laws: &[Law::Rfbl],
                    than: &[Law::Fbl],
                    margin,
                },
            )
        };
        assert!(judge(&by(0.30), &cells).holds());
        assert!(!judge(&by(0.35), &cells).holds());
        let equal = from_table(&[("r", &[(Law::Fbl, 1.0), (Law::Rfbl, 1.0)])]);
        assert!(!judge(&by(0.0), &equal).holds(), "equal is not below");
    }

    #[test]
    fn lowest_and_highest_name_the_extreme_law() {
        let cells = from_table(&[
            ("a", &[(Law::Rfbl, 0.1), (Law::SmcErl, 0.05), (Law::Asmc, 0.3)]),
            ("b", &[(Law::Rfbl, 0.1), (Law::SmcErl, 0.5), (Law::Asmc, 0.3)]),
        ]);
        let among = &TABLE_5_10_LAWS;
        assert!(
            judge(
                &finding(
                    &["a"],
                    Claim::Lowest {
                        laws: &[Law::SmcErl],
                        among
                    }
                ),
                &cells
            )
            .holds()
        );
        let Verdict::Fails(why) = judge(
            &finding(
                &["a", "b"],
                Claim::Lowest {
                    laws: &[Law::SmcErl],
                    among,
                },
            ),
            &cells,
        ) else {
            panic!("b has RFBL lowest")
        };
        assert_eq!(why, vec!["b: RFBL 0.1000 is lowest".to_owned()]);
        assert!(
            judge(
                &finding(
                    &["a"],
                    Claim::Highest {
                        laws: &[Law::Asmc],
                        among
                    }
                ),
                &cells
            )
            .holds()
        );
        assert!(
            !judge(
                &finding(
                    &["a", "b"],
                    Claim::Highest {
                        laws: &[Law::Asmc],
                        among
                    }
                ),
                &cells
            )
            .holds()
        );
    }

    #[test]
    fn trends_spreads_and_missing_cells() {
        let cells = from_table(&[
            ("e1", &[(Law::Rfbl, 0.1000), (Law::Asmc, 0.30)]),
            ("e2", &[(Law::Rfbl, 0.1005), (Law::Asmc, 0.29)]),
            ("e3", &[(Law::Rfbl, 0.1009), (Law::Asmc, 0.31)]),
        ]);
        let rows: &'static [&'static str] = &["e1", "e2", "e3"];
        let verdict = |rows: &'static [&'static str], claim| judge(&finding(rows, claim), &cells);
        let flat = |laws| Claim::Flat { laws, tolerance: 0.01 };
        assert!(
            verdict(
                rows,
                Claim::Grows {
                    laws: &[Law::Rfbl, Law::Asmc]
                }
            )
            .holds()
        );
        assert!(verdict(rows, flat(&[Law::Rfbl])).holds());
        assert!(!verdict(rows, flat(&[Law::Asmc])).holds());
        let equal = Claim::Equal {
            laws: &[Law::Rfbl, Law::Asmc],
            tolerance: 0.01,
        };
        assert!(!verdict(&["e1"], equal).holds());
        let missing = verdict(rows, Claim::Grows { laws: &[Law::Smc] });
        assert!(matches!(missing, Verdict::Missing(_)), "{missing:?}");
        let nan = from_table(&[("e1", &[(Law::Rfbl, f64::NAN)])]);
        let nan_verdict = judge(
            &finding(
                &["e1"],
                Claim::Flat {
                    laws: &[Law::Rfbl],
                    tolerance: 1.0,
                },
            ),
            &nan,
        );
        assert!(matches!(nan_verdict, Verdict::Missing(_)), "{nan_verdict:?}");
    }

    /// The findings the thesis' own printed tables contradict: §5.1 names ARFBL/MARFBL lowest
    /// where RFBL is, ASMC highest under a constant disturbance where SMC is; §5.3 says the
    /// RMSE rises with ε while ASMC's falls from ε = 0.5 to 1 yet ends higher (so "grows"
    /// holds as a trend), and ASMC is not the highest under the time-varying disturbance.
    #[test]
    fn the_thesis_tables_contradict_exactly_these_findings() {
        let contradicted: Vec<&str> = FINDINGS
            .iter()
            .filter(|f| !judge(f, |row, law| thesis_value(f.table, row, law)).holds())
            .map(|f| f.statement)
            .collect();
        assert_eq!(
            contradicted,
            vec![FINDINGS[0].statement, FINDINGS[3].statement, FINDINGS[11].statement],
            "{contradicted:#?}"
        );
        for f in FINDINGS {
            assert!(
                !matches!(
                    judge(f, |row, law| thesis_value(f.table, row, law)),
                    Verdict::Missing(_)
                ),
                "{}: a cell the thesis prints is not found",
                f.statement
            );
        }
    }
}
