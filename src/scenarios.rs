//! Every experiment behind the thesis' tables 5.3, 5.6, 5.9 and 5.10, defined here and
//! nowhere else.
//!
//! Common to all (docs/conventions.md): t ∈ [0, 10] s, q(0) = q̇(0) = 0, communication step
//! h = 1 ms, plant RK4 sub-steps of at most 1 ms, the thesis' sinusoids (§5.1.2, §5.2.2,
//! §5.3.2). Every table reports the **aggregate** RMSE `sqrt(mean_k mean_i e_ki²)` over
//! the 10 001 communication points, t = 0 and t = 10 s included; so do we.
//!
//! The controller always holds the nominal arm; the plant simulates the "true" arm of
//! [`PlantUncertainty`]. The thesis prints neither its perturbation sizes nor its
//! disturbance amplitudes ("random constant values were added to the original dynamical
//! parameters", §5.1.2). **The values below are ours**, chosen to be plausible:
//!
//! | robot | perturbation p, seed | payload | viscous friction | disturbance amplitude d̄_i |
//! |---|---|---|---|---|
//! | RR | ±20 %, seed 1 | 0.2 kg | 0.1 N·m·s/rad | 20 % of joint i's peak reference effort |
//! | SCARA | ±30 %, seed 2 | 2 kg | 0.1 | same rule |
//! | UR10 | ±30 %, seed 3 | 2 kg | 0.1 | same rule |
//!
//! **Disturbances are scaled per joint**: d̄_i = [`DISTURBANCE_FRACTION`] · max_t |τ_i(t)|,
//! τ(t) the inverse dynamics of the nominal arm along the reference (q_d, q̇_d, q̈_d),
//! sampled every 10 ms over the 10 s run ([`peak_reference_effort`]), with the sign that
//! adds to joint i's mean load (the actuator must push harder). A joint that carries
//! 119 N·m is disturbed by tens of N·m, the UR10 wrist by hundredths: each joint sees
//! the same relative disturbance. The constant row applies d̄, the time-varying row
//! d̄ sin(5 t), faster than the references (1–2 rad/s). The RR arm gets a smaller
//! perturbation and payload: its joint 2 is so light (d22 = 0.049 kg·m²) that ±20 % with
//! 0.2 kg is already the thesis' order of FBL error. Table 5.9 has no external disturbance
//! (it varies ε only). Every table also has a **nominal row** (plant = model, no
//! disturbance): what each law does when nothing is uncertain.
//!
//! Every scenario has a stable [`Scenario::name`], `<robot>.<table>.<row>.<law>` (e.g.
//! `ur10.5_10.constant.asmc`); [`Scenario::with_seed`] re-draws the perturbation for a
//! study over plant seeds.
//!
//! Gains: each law starts from its defaults, the gain rule of `src/control/gain_rule.rs`
//! (docs/control.md) for the arm at its default design (ω = 20 rad/s, ζ = 1, declared
//! model error 0.3, declared disturbance 25 % of each joint's effort scale, h = 1 ms); a
//! scenario lists only the overrides it needs (table 5.9: ε per row). The table generator
//! prints the full gain list of every run.

use crate::control::{Controller, GainError, Law};
use crate::dynamics::{Arm, ArmState, JointVector, Workspace, rr, scara, ur10};
use crate::imperfection::Imperfections;
use crate::simulate::{SimulationConfig, SimulationError, SimulationResult, simulate_imperfect};
use crate::trajectory::{Trajectory, thesis_rr, thesis_scara, thesis_ur10};
use crate::uncertainty::{Disturbance, DisturbanceKind, Perturbation, PlantModel, Uncertainty, UncertaintyError};

/// Angular frequency of every sinusoidal disturbance, rad/s (ours).
pub const DISTURBANCE_OMEGA: f64 = 5.0;

/// Disturbance amplitude as a fraction of each joint's peak reference effort.
pub const DISTURBANCE_FRACTION: f64 = 0.2;

/// max_t |τ_i(t)| and the sign of mean_t τ_i(t) (+1 where the mean is 0), τ the inverse
/// dynamics of `arm` along `trajectory` every 10 ms over [0, 10] s.
pub fn peak_reference_effort<const N: usize>(
    arm: &Arm<N>,
    trajectory: &Trajectory<N>,
) -> (JointVector<N>, JointVector<N>) {
    let mut ws = Workspace::new();
    let mut peak = JointVector::<N>::zeros();
    let mut sum = JointVector::<N>::zeros();
    for k in 0..=1000 {
        let r = trajectory.sample(k as f64 * 0.01);
        let tau = arm.inverse_dynamics(&r.q, &r.qd, &r.qdd, &mut ws);
        peak = peak.zip_map(&tau, |p, t| p.max(t.abs()));
        sum += tau;
    }
    (peak, sum.map(|m| if m < 0.0 { -1.0 } else { 1.0 }))
}

/// d̄_i = −[`DISTURBANCE_FRACTION`] · peak_i · sign(mean τ_i): per joint, against the load.
pub fn scaled_disturbance<const N: usize>(arm: &Arm<N>, trajectory: &Trajectory<N>) -> JointVector<N> {
    let (peak, sign) = peak_reference_effort(arm, trajectory);
    -(peak * DISTURBANCE_FRACTION).component_mul(&sign)
}

/// Payload of the tables' RR plant, kg (at the last link's frame origin, as
/// [`Uncertainty::apply`] places it).
pub const RR_PAYLOAD_MASS: f64 = 0.2;
/// Payload of the tables' SCARA plant, kg.
pub const SCARA_PAYLOAD_MASS: f64 = 2.0;
/// Payload of the tables' UR10 plant, kg.
pub const UR10_PAYLOAD_MASS: f64 = 2.0;

/// The uncertainty of one robot, without its disturbance (see the module table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantUncertainty<const N: usize> {
    pub perturbation: Perturbation,
    pub payload_mass: f64,
    pub friction: JointVector<N>,
    /// Amplitudes used by the constant and the sinusoidal disturbance.
    pub disturbance_amplitude: JointVector<N>,
}

impl<const N: usize> PlantUncertainty<N> {
    /// The full plant description with the disturbance of `kind`.
    pub fn with_disturbance(&self, kind: DisturbanceKind) -> Uncertainty<N> {
        Uncertainty {
            perturbation: self.perturbation,
            payload_mass: self.payload_mass,
            friction: self.friction,
            disturbance: Disturbance::from_parameters(
                kind,
                self.disturbance_amplitude,
                JointVector::repeat(DISTURBANCE_OMEGA),
                JointVector::zeros(),
            ),
        }
    }
}

/// RR: ±20 % (seed 1), 0.2 kg payload, 0.1 N·m·s/rad friction, scaled disturbance.
pub fn rr_uncertainty() -> PlantUncertainty<2> {
    PlantUncertainty {
        perturbation: Perturbation::new(0.2, 1),
        payload_mass: RR_PAYLOAD_MASS,
        friction: JointVector::repeat(0.1),
        disturbance_amplitude: scaled_disturbance(&rr(), &thesis_rr()),
    }
}

/// SCARA: ±30 % (seed 2), 2 kg payload, friction 0.1, scaled disturbance.
pub fn scara_uncertainty() -> PlantUncertainty<4> {
    PlantUncertainty {
        perturbation: Perturbation::new(0.3, 2),
        payload_mass: SCARA_PAYLOAD_MASS,
        friction: JointVector::repeat(0.1),
        disturbance_amplitude: scaled_disturbance(&scara(), &thesis_scara()),
    }
}

/// UR10: ±30 % (seed 3), 2 kg payload, friction 0.1, scaled disturbance.
pub fn ur10_uncertainty() -> PlantUncertainty<6> {
    PlantUncertainty {
        perturbation: Perturbation::new(0.3, 3),
        payload_mass: UR10_PAYLOAD_MASS,
        friction: JointVector::repeat(0.1),
        disturbance_amplitude: scaled_disturbance(&ur10(), &thesis_ur10()),
    }
}

/// The label of the nominal row every disturbance table starts with.
pub const NOMINAL_ROW: &str = "Nominal (plant = model)";

/// A short stable key of a row label, for [`Scenario::name`].
pub fn row_key(row: &str) -> String {
    match row {
        NOMINAL_ROW => "nominal".into(),
        "No Error" => "none".into(),
        "Constant Error" => "constant".into(),
        "Time-varying Error" => "sinusoidal".into(),
        other => other
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '.' { c } else { '_' })
            .collect::<String>()
            .replace("ε", "epsilon"),
    }
}

/// The three disturbance rows of tables 5.3, 5.6 and 5.10, with the thesis' row names.
pub const DISTURBANCE_ROWS: [(DisturbanceKind, &str); 3] = [
    (DisturbanceKind::None, "No Error"),
    (DisturbanceKind::Constant, "Constant Error"),
    (DisturbanceKind::Sinusoidal, "Time-varying Error"),
];

/// Why a scenario produced no result.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioError {
    Gains(GainError),
    Uncertainty(UncertaintyError),
    Simulation(SimulationError),
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Gains(e) => write!(f, "gains: {e}"),
            Self::Uncertainty(e) => write!(f, "uncertainty: {e}"),
            Self::Simulation(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// One closed-loop run: a cell of a thesis table, or an extra run of a finding check.
#[derive(Clone, Debug)]
pub struct Scenario<const N: usize> {
    /// "5.3", "5.6", "5.9", "5.10", or "finding" for the extra runs.
    pub table: &'static str,
    /// The table's row label ("No Error", "ε = 0.5", …).
    pub row: String,
    pub law: Law,
    /// Overrides of the law's defaults for this arm, by parameter name.
    pub gains: Vec<(&'static str, f64)>,
    /// The nominal arm (what the controller holds).
    pub nominal: fn() -> Arm<N>,
    /// The true plant relative to `nominal`.
    pub uncertainty: Uncertainty<N>,
    /// Torque limit, measurement noise and delay (none in the thesis' tables).
    pub imperfections: Imperfections<N>,
    pub trajectory: Trajectory<N>,
    pub initial: ArmState<N>,
    pub config: SimulationConfig,
    /// The thesis' aggregate RMSE for this cell, when the table prints one.
    pub thesis_rmse: Option<f64>,
}

impl<const N: usize> Scenario<N> {
    /// The stable name `<robot>.<table>.<row>.<law>`, e.g. `rr.5_3.constant.fbl`
    /// (`finding` runs: `<robot>.finding.<row>.<law>`).
    pub fn name(&self) -> String {
        let row = if self.row.starts_with("ε = ") {
            format!("epsilon_{}", &self.row["ε = ".len()..])
        } else {
            row_key(&self.row)
        };
        format!(
            "{}.{}.{}.{}",
            (self.nominal)().name,
            self.table.replace('.', "_"),
            row,
            self.law.name()
        )
    }

    /// The same scenario on the plant drawn with `seed` (unchanged if it has no
    /// perturbation, e.g. the nominal row).
    pub fn with_seed(&self, seed: u64) -> Self {
        let mut scenario = self.clone();
        if scenario.uncertainty.perturbation.relative_size > 0.0 {
            scenario.uncertainty.perturbation.seed = seed;
        }
        scenario
    }

    /// The same scenario with the thesis' printed gains (`design.preset = 1`) in place of the
    /// gain rule's; the scenario's own overrides (table 5.9's ε) still apply over them.
    pub fn with_thesis_gains(&self) -> Self {
        let mut scenario = self.clone();
        scenario.gains.insert(0, ("design.preset", 1.0));
        scenario
    }

    /// The plant FMU's start values that make `<robot>_plant` this scenario's true plant
    /// (names as the plant FMU declares them; q0 = qd0 = 0 are its defaults).
    pub fn plant_parameters(&self) -> Vec<(String, f64)> {
        let u = &self.uncertainty;
        let mut list = vec![
            ("uncertainty".to_owned(), u.perturbation.relative_size),
            ("seed".to_owned(), u.perturbation.seed as f64),
            ("payload_mass".to_owned(), u.payload_mass),
            ("disturbance_kind".to_owned(), u.disturbance.kind() as i32 as f64),
        ];
        let zero = JointVector::<N>::zeros();
        let (amplitude, omega, phase) = match u.disturbance {
            Disturbance::None => (zero, zero, zero),
            Disturbance::Constant { torque } => (torque, zero, zero),
            Disturbance::Sinusoidal {
                amplitude,
                omega,
                phase,
            } => (amplitude, omega, phase),
        };
        for i in 0..N {
            list.push((format!("friction[{}]", i + 1), u.friction[i]));
            list.push((format!("disturbance_amplitude[{}]", i + 1), amplitude[i]));
            list.push((format!("disturbance_omega[{}]", i + 1), omega[i]));
            list.push((format!("disturbance_phase[{}]", i + 1), phase[i]));
        }
        list
    }

    /// The law on the nominal arm with this scenario's gains.
    pub fn controller(&self) -> Result<Box<dyn Controller<N>>, GainError> {
        self.law.build((self.nominal)(), &self.gains)
    }

    /// The true plant.
    pub fn plant(&self) -> Result<PlantModel<N>, UncertaintyError> {
        self.uncertainty.apply(&(self.nominal)())
    }

    /// Runs the scenario (full history recorded).
    pub fn run(&self) -> Result<SimulationResult<N>, ScenarioError> {
        let plant = self.plant().map_err(ScenarioError::Uncertainty)?;
        let mut controller = self.controller().map_err(ScenarioError::Gains)?;
        simulate_imperfect(
            &plant,
            &self.imperfections,
            controller.as_mut(),
            &self.trajectory,
            self.initial,
            &self.config,
        )
        .map_err(ScenarioError::Simulation)
    }
}

/// Runs every scenario on every core and hands each result to `measure`; the measures come
/// back in the order of `scenarios`, whichever thread finished first, so a study's output
/// does not depend on the machine.
pub fn run_each<const N: usize, T: Send>(
    scenarios: &[Scenario<N>],
    measure: impl Fn(&Scenario<N>, Result<SimulationResult<N>, ScenarioError>) -> T + Sync,
) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let measured = std::sync::Mutex::new(Vec::with_capacity(scenarios.len()));
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..threads.min(scenarios.len()) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(scenario) = scenarios.get(k) else { break };
                    let value = measure(scenario, scenario.run());
                    // A panicking `measure` poisons the lock; the scope re-raises that panic.
                    measured.lock().unwrap().push((k, value));
                }
            });
        }
    });
    let mut measured = measured.into_inner().unwrap();
    measured.sort_by_key(|&(k, _)| k);
    measured.into_iter().map(|(_, value)| value).collect()
}

/// The default experiment of docs/conventions.md: 10 s, h = 1 ms, internal step 1 ms.
pub fn thesis_config() -> SimulationConfig {
    SimulationConfig::default()
}

#[allow(clippy::too_many_arguments)]
fn scenario<const N: usize>(
    table: &'static str,
    row: &str,
    law: Law,
    gains: Vec<(&'static str, f64)>,
    nominal: fn() -> Arm<N>,
    uncertainty: Uncertainty<N>,
    trajectory: Trajectory<N>,
    thesis_rmse: Option<f64>,
) -> Scenario<N> {
    Scenario {
        table,
        row: row.to_owned(),
        law,
        gains,
        nominal,
        uncertainty,
        imperfections: Imperfections::none(),
        trajectory,
        initial: ArmState::zeros(),
        config: thesis_config(),
        thesis_rmse,
    }
}

/// Table 5.3 (RR): columns FBL, RFBL, ARFBL, MARFBL, SMC, ASMC.
pub const TABLE_5_3_LAWS: [Law; 6] = [Law::Fbl, Law::Rfbl, Law::Arfbl, Law::Marfbl, Law::Smc, Law::Asmc];
/// Table 5.3 as printed: rows No / Constant / Time-varying Error, columns as the laws.
pub const TABLE_5_3_THESIS: [[f64; 6]; 3] = [
    [0.0775, 0.0499, 0.0494, 0.0495, 0.0591, 0.1171],
    [0.2078, 0.1274, 0.1281, 0.1282, 0.3695, 0.1722],
    [0.0968, 0.0602, 0.0606, 0.0607, 0.0831, 0.1119],
];

/// Table 5.6 (SCARA): columns FBL, RFBL, ARFBL, MARFBL.
pub const TABLE_5_6_LAWS: [Law; 4] = [Law::Fbl, Law::Rfbl, Law::Arfbl, Law::Marfbl];
pub const TABLE_5_6_THESIS: [[f64; 4]; 3] = [
    [0.1125, 0.1125, 0.1125, 0.1125],
    [0.1234, 0.1233, 0.1234, 0.1234],
    [0.1307, 0.1307, 0.1307, 0.1307],
];

/// Table 5.9 (UR10, no external disturbance): columns ASMC, RFBL, SMC-ERL, SMC-MERL;
/// rows the boundary-layer width ε of eq. 4.33 / 4.42.
pub const TABLE_5_9_LAWS: [Law; 4] = [Law::Asmc, Law::Rfbl, Law::SmcErl, Law::SmcMerl];
pub const TABLE_5_9_EPSILONS: [f64; 4] = [0.5, 1.0, 3.0, 5.0];

/// Plant seeds of the 30-seed interval study of every table cell (docs/thesis_tables.md,
/// the plots, the Monte Carlo study files of `examples/studies/`): none of the tables' own
/// seeds (1–3) nor the bar test's (7, 8).
pub const STUDY_SEEDS: std::ops::RangeInclusive<u64> = 1001..=1030;
pub const TABLE_5_9_THESIS: [[f64; 4]; 4] = [
    [0.3005, 0.1326, 0.0264, 0.1133],
    [0.3002, 0.1332, 0.0288, 0.1297],
    [0.3077, 0.1337, 0.0309, 0.1379],
    [0.3147, 0.1338, 0.0315, 0.1397],
];

/// Table 5.10 (UR10): columns RFBL, SMC-ERL, ASMC.
pub const TABLE_5_10_LAWS: [Law; 3] = [Law::Rfbl, Law::SmcErl, Law::Asmc];
pub const TABLE_5_10_THESIS: [[f64; 3]; 3] = [
    [0.1057, 0.0336, 0.3444],
    [0.2087, 0.2867, 0.3217],
    [0.2342, 0.4249, 0.3475],
];

fn disturbance_table<const N: usize, const L: usize>(
    table: &'static str,
    laws: &[Law; L],
    thesis: &[[f64; L]; 3],
    nominal: fn() -> Arm<N>,
    uncertainty: PlantUncertainty<N>,
    trajectory: Trajectory<N>,
    overrides: fn(Law) -> Vec<(&'static str, f64)>,
) -> Vec<Scenario<N>> {
    let mut scenarios = Vec::with_capacity(4 * L);
    for law in laws {
        scenarios.push(scenario(
            table,
            NOMINAL_ROW,
            *law,
            overrides(*law),
            nominal,
            Uncertainty::nominal(),
            trajectory,
            None,
        ));
    }
    for (r, (kind, row)) in DISTURBANCE_ROWS.iter().enumerate() {
        for (c, law) in laws.iter().enumerate() {
            scenarios.push(scenario(
                table,
                row,
                *law,
                overrides(*law),
                nominal,
                uncertainty.with_disturbance(*kind),
                trajectory,
                Some(thesis[r][c]),
            ));
        }
    }
    scenarios
}

/// Table 5.3: the RR arm, six laws × three disturbances (row-major).
pub fn table_5_3() -> Vec<Scenario<2>> {
    disturbance_table(
        "5.3",
        &TABLE_5_3_LAWS,
        &TABLE_5_3_THESIS,
        rr,
        rr_uncertainty(),
        thesis_rr(),
        |_| Vec::new(),
    )
}

/// Table 5.6: the SCARA arm, four feedback-linearization laws × three disturbances.
pub fn table_5_6() -> Vec<Scenario<4>> {
    disturbance_table(
        "5.6",
        &TABLE_5_6_LAWS,
        &TABLE_5_6_THESIS,
        scara,
        scara_uncertainty(),
        thesis_scara(),
        |_| Vec::new(),
    )
}

/// Table 5.9: the UR10 without external disturbance, four laws × ε ∈ {0.5, 1, 3, 5}
/// (row-major). ε is the boundary layer of every law's switching term.
pub fn table_5_9() -> Vec<Scenario<6>> {
    let uncertainty = ur10_uncertainty().with_disturbance(DisturbanceKind::None);
    let mut scenarios = Vec::with_capacity(16);
    for (r, epsilon) in TABLE_5_9_EPSILONS.iter().enumerate() {
        for (c, law) in TABLE_5_9_LAWS.iter().enumerate() {
            scenarios.push(scenario(
                "5.9",
                &format!("ε = {epsilon}"),
                *law,
                vec![("epsilon", *epsilon)],
                ur10,
                uncertainty,
                thesis_ur10(),
                Some(TABLE_5_9_THESIS[r][c]),
            ));
        }
    }
    scenarios
}

/// Table 5.10: the UR10, RFBL, SMC-ERL and ASMC × three disturbances.
pub fn table_5_10() -> Vec<Scenario<6>> {
    disturbance_table(
        "5.10",
        &TABLE_5_10_LAWS,
        &TABLE_5_10_THESIS,
        ur10,
        ur10_uncertainty(),
        thesis_ur10(),
        |_| Vec::new(),
    )
}

/// Rated joint torques of the UR10, N·m (Universal Robots' UR10 technical specification,
/// joint sizes 4, 4, 3, 2, 2, 2: 330, 330, 150, 56, 56, 56 N·m).
pub const UR10_RATED_TORQUE: [f64; 6] = [330.0, 330.0, 150.0, 56.0, 56.0, 56.0];

/// For arms without a manufacturer (RR, SCARA): the rated effort is this multiple of the
/// peak effort of the nominal arm carrying its rated payload along the thesis reference
/// ([`rated_effort_carrying`]). The factor is the margin for what the model does not know:
/// the tables perturb every mass and inertia by up to 30 % (the declared model error of the
/// gain rule, 1/(1 − 0.3) = 1.43), and a feedback law needs headroom above the reference's
/// effort to remove an error.
pub const RATED_EFFORT_FACTOR: f64 = 2.0;

/// Standard deviation of the measurement noise on q (rad, or m on a prismatic joint): a
/// coarse encoder, 0.06°.
pub const NOISE_Q_STD: f64 = 1e-3;
/// Standard deviation of the measurement noise on q̇ (rad/s or m/s): a velocity
/// differentiated from that encoder and filtered.
pub const NOISE_QD_STD: f64 = 1e-2;
/// Seed of the measurement noise in the imperfection rows.
pub const NOISE_SEED: u64 = 17;
/// Measurement delay of the delay rows, communication steps (5 ms at h = 1 ms, a
/// fieldbus-and-middleware latency).
pub const DELAY_STEPS: usize = 5;

/// Row labels of the imperfection rows, in order.
pub const TORQUE_LIMIT_ROW: &str = "No Error + torque limit";
pub const NOISE_ROW: &str = "No Error + noise";
pub const DELAY_ROW: &str = "No Error + delay k=5";

/// The payload the rated effort of a built-in arm without a manufacturer's rating is sized
/// for: the tables' ([`RR_PAYLOAD_MASS`], [`SCARA_PAYLOAD_MASS`]); 0 for any other name.
pub fn rated_payload_mass(arm_name: &str) -> f64 {
    match arm_name {
        "rr" => RR_PAYLOAD_MASS,
        "scara" => SCARA_PAYLOAD_MASS,
        _ => 0.0,
    }
}

/// The rated effort per joint of a built-in arm: [`UR10_RATED_TORQUE`] for the UR10, else
/// [`rated_effort_carrying`] its rated payload ([`rated_payload_mass`]): for RR and SCARA
/// [`RATED_EFFORT_FACTOR`] × the peak effort of the nominal arm carrying the tables'
/// payload along `trajectory`. Sized on the loaded arm because a payload at the tip is what
/// the tables' plants carry and what a joint near the tip feels most (SCARA joint 4: 2 × the
/// bare arm's peak is 1.88 N·m, the tables' perturbed plant with its 2 kg needs 2.11 N·m).
pub fn rated_effort<const N: usize>(arm: &Arm<N>, trajectory: &Trajectory<N>) -> JointVector<N> {
    if N == 6 && arm.name == "ur10" {
        JointVector::from_iterator(UR10_RATED_TORQUE.iter().copied())
    } else {
        rated_effort_carrying(arm, trajectory, rated_payload_mass(&arm.name))
    }
}

/// [`RATED_EFFORT_FACTOR`] × the peak effort along `trajectory` ([`peak_reference_effort`])
/// of `arm` carrying a point mass of `payload_mass` kg at its last link's frame origin (where
/// [`Uncertainty::apply`] puts the tables' payload); `payload_mass = 0` is the bare arm.
pub fn rated_effort_carrying<const N: usize>(
    arm: &Arm<N>,
    trajectory: &Trajectory<N>,
    payload_mass: f64,
) -> JointVector<N> {
    let mut carrying = arm.clone();
    if payload_mass > 0.0
        && let Some(end_link) = carrying.links.last_mut()
    {
        *end_link = end_link.with_point_mass(payload_mass, nalgebra::Vector3::zeros());
    }
    peak_reference_effort(&carrying, trajectory).0 * RATED_EFFORT_FACTOR
}

/// The three imperfection rows of a disturbance table: each of its "No Error" cells again
/// with (a) the rated torque limit, (b) measurement noise σ_q = [`NOISE_Q_STD`],
/// σ_q̇ = [`NOISE_QD_STD`] on every joint, (c) a delay of [`DELAY_STEPS`] steps.
pub fn imperfection_rows<const N: usize>(table: &[Scenario<N>]) -> Vec<Scenario<N>> {
    let base: Vec<&Scenario<N>> = table.iter().filter(|s| s.row == DISTURBANCE_ROWS[0].1).collect();
    let mut rows = Vec::with_capacity(3 * base.len());
    for (label, pick) in [(TORQUE_LIMIT_ROW, 0), (NOISE_ROW, 1), (DELAY_ROW, 2)] {
        for s in &base {
            let mut c = (*s).clone();
            c.row = label.to_owned();
            c.thesis_rmse = None;
            match pick {
                0 => c.imperfections.torque_limit = rated_effort(&(c.nominal)(), &c.trajectory),
                1 => {
                    c.imperfections.noise_q_std = JointVector::repeat(NOISE_Q_STD);
                    c.imperfections.noise_qd_std = JointVector::repeat(NOISE_QD_STD);
                    c.imperfections.noise_seed = NOISE_SEED;
                }
                _ => c.imperfections.delay_steps = DELAY_STEPS,
            }
            rows.push(c);
        }
    }
    rows
}

/// Boundary-layer width of the chattering-free SMC run of the sign-law check: the
/// thesis' fig. 5.7 value ε = 8.
pub const SMC_SMOOTH_EPSILON: f64 = 8.0;

/// Extra RR runs (no disturbance) for the findings of §5.1.4–5.1.5: RFBL and SMC with the
/// sign law (ε = 0) and with the rule's boundary layer (SMC also at ε = 8, fig. 5.7); ARFBL
/// and MARFBL for the ρ evolution of fig. 5.6, and RFBL with ρ from the state-dependent
/// bound of eq. 4.28 as the reference value; FBL and RFBL with the thesis' printed gains.
pub fn rr_findings() -> Vec<Scenario<2>> {
    let uncertainty = rr_uncertainty().with_disturbance(DisturbanceKind::None);
    let run = |row: &str, law: Law, gains: Vec<(&'static str, f64)>| {
        scenario("finding", row, law, gains, rr, uncertainty, thesis_rr(), None)
    };
    vec![
        run("RFBL sign law", Law::Rfbl, vec![("epsilon", 0.0)]),
        run("RFBL boundary layer", Law::Rfbl, vec![]),
        run("SMC sign law", Law::Smc, vec![("epsilon", 0.0)]),
        run("SMC boundary layer", Law::Smc, vec![]),
        run("SMC epsilon = 8", Law::Smc, vec![("epsilon", SMC_SMOOTH_EPSILON)]),
        run("ARFBL", Law::Arfbl, vec![]),
        run("MARFBL", Law::Marfbl, vec![]),
        run("RFBL rho from bound", Law::Rfbl, vec![("rho_from_bound", 1.0)]),
        run("FBL thesis gains", Law::Fbl, vec![("design.preset", 1.0)]),
        run("RFBL thesis gains", Law::Rfbl, vec![("design.preset", 1.0)]),
    ]
}

/// Duration of the fig. 5.6 runs ([`fig_5_6`]), s.
pub const FIG_5_6_DURATION: f64 = 20.0;
/// Plant seeds of the fig. 5.6 runs: table 5.3's own (1) and ten more.
pub const FIG_5_6_SEEDS: std::ops::RangeInclusive<u64> = 1..=11;
/// The row of table 5.3 the fig. 5.6 runs use.
pub const FIG_5_6_ROW: &str = "Time-varying Error";
/// The fig. 5.6 row for RFBL with ρ from the bound of eq. 4.28 (the reference).
pub const FIG_5_6_BOUND: &str = "rho from bound";

/// Fig. 5.6 on the numbers: ARFBL and MARFBL on their defaults (ρ free to adapt from 0)
/// and RFBL with ρ from the bound of eq. 4.28 at the current ‖ξ‖ (row [`FIG_5_6_BOUND`]),
/// over [`FIG_5_6_DURATION`] on table 5.3's time-varying row, for every seed of
/// [`FIG_5_6_SEEDS`]; history recorded. Row: `seed <k>` (the bound runs: `seed <k>, rho
/// from bound`).
pub fn fig_5_6() -> Vec<Scenario<2>> {
    let base = table_5_3()
        .into_iter()
        .find(|s| s.row == FIG_5_6_ROW && s.law == Law::Arfbl)
        .expect("table 5.3 has the time-varying row");
    let mut runs = Vec::new();
    for seed in FIG_5_6_SEEDS {
        for (law, gains, label) in [
            (Law::Arfbl, vec![], String::new()),
            (Law::Marfbl, vec![], String::new()),
            (Law::Rfbl, vec![("rho_from_bound", 1.0)], format!(", {FIG_5_6_BOUND}")),
        ] {
            let mut s = base.with_seed(seed);
            s.table = "fig 5.6";
            s.row = format!("seed {seed}{label}");
            s.law = law;
            s.gains = gains;
            s.thesis_rmse = None;
            s.config.duration = FIG_5_6_DURATION;
            s.config.record_history = true;
            runs.push(s);
        }
    }
    runs
}

/// Exponential-reaching gain K1 of the stiffer SMC-ERL variant in [`ur10_findings`].
pub const UR10_STIFF_ERL_K1: f64 = 50.0;

/// Extra UR10 runs (no disturbance): SMC-ERL with K1 = 50 on every joint, and ASMC and
/// SMC with the thesis' printed gains (ρ₀ = (30, 60, 10, 10, 10, 10), ε = 7).
pub fn ur10_findings() -> Vec<Scenario<6>> {
    let uncertainty = ur10_uncertainty().with_disturbance(DisturbanceKind::None);
    let k1: Vec<(&'static str, f64)> = ["k1[1]", "k1[2]", "k1[3]", "k1[4]", "k1[5]", "k1[6]"]
        .into_iter()
        .map(|name| (name, UR10_STIFF_ERL_K1))
        .collect();
    let run = |row: &str, law: Law, gains: Vec<(&'static str, f64)>| {
        scenario("finding", row, law, gains, ur10, uncertainty, thesis_ur10(), None)
    };
    vec![
        run("SMC-ERL K1 = 50", Law::SmcErl, k1),
        run("ASMC thesis gains", Law::Asmc, vec![("design.preset", 1.0)]),
        run("SMC thesis gains", Law::Smc, vec![("design.preset", 1.0)]),
    ]
}
