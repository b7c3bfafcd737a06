//! Scenario files (TOML): one experiment — the robot, the controller, the commands, the servo, sensors
//! and actuators, the initial state and the time span — plus variants of it (e.g. the three filter time
//! constants of Fig 6), the paper's claims to check, and the plots to draw.
//!
//! Parsing is serde with `deny_unknown_fields`, so a misspelt key is reported with its line; everything
//! serde cannot know (a missing model file, a command for a coordinate the robot lacks, overlapping
//! segments, unstable poles, a negative rate) is checked by [`ScenarioSet::load`] before anything runs, and
//! each error names the file and the key.
#![allow(non_snake_case)]

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tiptoe_core::command::{Command, CommandSpec, Segment};
use tiptoe_core::design::{MotionGains, PoleSet, ZeroSet};
use tiptoe_core::Model;

use crate::overrides::Override;

/// A scenario error: the file, the key, and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}{reason}")]
pub struct ScenarioError {
    /// The scenario file.
    pub file: String,
    /// `key: ` (dotted path, with the variant if any), or empty.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

/// The scenario file as written (one variant's worth, after merging the variant's overrides).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name, used for output files (e.g. `fig05-tracking`).
    pub name: String,
    /// Title for plots and tables.
    #[serde(default)]
    pub title: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The simulated robot's model file, relative to the scenario file.
    pub model: PathBuf,
    /// Changes to the simulated robot's bodies (a robot that differs from its model file).
    #[serde(default, skip_serializing_if = "RobotSpec::is_empty")]
    pub robot: RobotSpec,
    /// The controller's model, if it differs from the robot (§5.4).
    #[serde(default)]
    pub controller_model: Option<ControllerModelSpec>,
    /// The time span and output sampling.
    pub time: TimeSpec,
    /// Integrator settings (default: ode45-like, rel tol 1e-6).
    #[serde(default)]
    pub integrator: IntegratorSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// The initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Commands, one per coordinate (`y2`, `y3`, ...); missing ones hold the initial value.
    #[serde(default)]
    pub command: Vec<CommandEntry>,
    /// Between controller and robot: continuous or sampled-data control.
    #[serde(default)]
    pub servo: ServoSpec,
    /// Sensor errors.
    #[serde(default)]
    pub sensors: SensorSpec,
    /// Actuator torque limits, one entry per limited joint.
    #[serde(default)]
    pub actuator: Vec<ActuatorSpec>,
    /// When a run counts as a fall.
    #[serde(default)]
    pub fall: FallSpec,
    /// Variants of this scenario, each overriding some keys.
    #[serde(default)]
    pub variant: Vec<VariantSpec>,
    /// The paper's numbers to compare with.
    #[serde(default)]
    pub paper: Vec<PaperClaim>,
    /// Numbers of one's own to measure on the run (`[[metric]]`), each with an optional bound of one's
    /// own; not claims of the paper.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metric: Vec<UserMetric>,
    /// The paper's unknown command sizes as we inferred them from one of its stated numbers.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inferred: Vec<Inferred>,
    /// Figures to draw.
    #[serde(default)]
    pub plot: Vec<PlotSpec>,
    /// Pictures of the robot at chosen times, side by side (a film strip of the motion).
    #[serde(default)]
    pub snapshots: Vec<SnapshotSpec>,
    /// Animations of the run (GIF and HTML), as the paper's videos.
    #[serde(default)]
    pub animation: Vec<AnimationSpec>,
}

/// An animation of one variant's run: `NAME.gif` and `NAME.html` (and `NAME.svg` if asked) beside the
/// results (see [`crate::animate`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnimationSpec {
    /// File name (without extension).
    pub name: String,
    /// Which variant (label); default the first.
    #[serde(default)]
    pub variant: Option<String>,
    /// Frames per second (default 25).
    #[serde(default)]
    pub fps: Option<f64>,
    /// Simulated seconds per second of playback (default 1, real time).
    #[serde(default)]
    pub speed: Option<f64>,
    /// `[width, height]` in pixels (default 640 × 480).
    #[serde(default)]
    pub size: Option<[u32; 2]>,
    /// Which files: `"gif"`, `"html"`, `"svg"` (default `["gif", "html"]`).
    #[serde(default)]
    pub formats: Option<Vec<String>>,
}

/// A film strip: the robot drawn at each of `times`, left to right.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotSpec {
    /// File name (without extension).
    pub name: String,
    /// Title.
    #[serde(default)]
    pub title: String,
    /// The times (s).
    pub times: Vec<f64>,
    /// Which variant (label); default the first.
    #[serde(default)]
    pub variant: Option<String>,
    /// Resolution of the PNG (pixels per inch, at least 50); default 100. The strip's size follows
    /// from its frames (9 in across at most frames); its text and lines keep their size on paper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dpi: Option<f64>,
    /// Which files: `"png"`, `"svg"` (default both).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formats: Option<Vec<String>>,
}

impl SnapshotSpec {
    /// The size on paper this strip asks for: its resolution only.
    pub fn paper(&self) -> crate::plot::PaperSize {
        crate::plot::PaperSize {
            dpi: self.dpi,
            ..Default::default()
        }
    }
}

/// The controller's own model: another file, and/or changes to bodies.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ControllerModelSpec {
    /// Another model file (relative to the scenario); default: the robot's.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Changes to bodies of that model.
    #[serde(default)]
    pub change: Vec<BodyChange>,
}

/// Changes to the simulated robot, applied to the bodies of its model file.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Changes to bodies of the robot's model file.
    #[serde(default)]
    pub change: Vec<BodyChange>,
}

impl RobotSpec {
    /// No change.
    pub fn is_empty(&self) -> bool {
        self.change.is_empty()
    }
}

/// A change to one body of a model (the controller's, or the simulated robot's).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyChange {
    /// The body's name.
    pub body: String,
    /// New mass (kg).
    #[serde(default)]
    pub mass: Option<f64>,
    /// New inertia about the CoM (kg m²).
    #[serde(default)]
    pub inertia: Option<f64>,
    /// New radius of gyration (m): inertia = mass × r².
    #[serde(default)]
    pub radius_of_gyration: Option<f64>,
    /// New CoM (m).
    #[serde(default)]
    pub com: Option<[f64; 2]>,
}

/// Time span.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Start (s); the paper's runs start at -2 s.
    #[serde(default = "default_start")]
    pub start: f64,
    /// End (s).
    pub end: f64,
    /// Output sample period of the trajectory (s).
    #[serde(default = "default_output_dt")]
    pub output_dt: f64,
}
fn default_start() -> f64 {
    -2.0
}
fn default_output_dt() -> f64 {
    0.002
}

/// Integrator settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    /// The method: `"dopri5"` (Dormand-Prince 5(4) with `ode45`'s error control, the paper's; default)
    /// or `"dop853"` (Dormand-Prince 8(5,3) with Hairer's error control: fewer evaluations at tight
    /// tolerances). See `crate::ode`.
    #[serde(default)]
    pub method: crate::ode::Method,
    /// Relative tolerance (the paper: 1e-6).
    #[serde(default = "default_rtol")]
    pub rel_tol: f64,
    /// Absolute tolerance (ode45's default 1e-6).
    #[serde(default = "default_atol")]
    pub abs_tol: f64,
    /// Largest step (s); default ode45's tenth of the span.
    #[serde(default)]
    pub max_step: Option<f64>,
}
fn default_rtol() -> f64 {
    1e-6
}
fn default_atol() -> f64 {
    1e-6
}
impl Default for IntegratorSpec {
    fn default() -> Self {
        IntegratorSpec {
            method: crate::ode::Method::Dopri5,
            rel_tol: 1e-6,
            abs_tol: 1e-6,
            max_step: None,
        }
    }
}

/// The controller.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which control law: `"featherstone-2017"` (the paper's, default), `"lqr"`, `"azad-2016"`,
    /// `"grizzle-2005"`.
    #[serde(default)]
    pub kind: ControllerKind,
    /// The keys of kind `"lqr"`.
    #[serde(default)]
    pub lqr: Option<LqrSpec>,
    /// The keys of kind `"azad-2016"`.
    #[serde(default, rename = "azad-2016")]
    pub azad_2016: Option<Azad2016Spec>,
    /// The keys of kind `"grizzle-2005"`.
    #[serde(default, rename = "grizzle-2005")]
    pub grizzle_2005: Option<Grizzle2005Spec>,
    /// The four balance poles of the paper's controller, e.g. `"-1/Tc,-20,-20,-20"` (required for kind
    /// `"featherstone-2017"`; the top-level keys below are that kind's).
    #[serde(default)]
    pub poles: String,
    /// Up to two feedforward zeros, e.g. `"-20,-20"`; empty for none.
    #[serde(default)]
    pub zeros: String,
    /// The two poles of the y3 motion controller.
    #[serde(default = "default_motion_poles")]
    pub motion_poles: String,
    /// Balance motion W over q2..qn (default y2 = q2).
    #[serde(default)]
    pub y2: Option<Vec<f64>>,
    /// `"every-tick"` (the paper's) or `"fixed"` (designed at the initial configuration).
    #[serde(default)]
    pub gains: GainsSpec,
    /// The acausal filter.
    #[serde(default)]
    pub filter: FilterSpec,
    /// Redefinitions of y2 during the run.
    #[serde(default)]
    pub redefine: Vec<Redefine>,
    /// IMU drift compensation: the rate (1/s) at which the controller estimates the error of the q1
    /// reading from the mean of its L̇ (beyond the paper; needs sampled-data control).
    #[serde(default)]
    pub imu_drift_rate: Option<f64>,
}
/// The control law of a scenario.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's controller.
    #[default]
    #[serde(rename = "featherstone-2017")]
    Featherstone2017,
    /// LQR balancing (Spong 1995's balancing part).
    Lqr,
    /// Azad and Featherstone (2016), reconstructed.
    #[serde(rename = "azad-2016")]
    Azad2016,
    /// Grizzle, Moog and Chevallereau (2005), derived.
    #[serde(rename = "grizzle-2005")]
    Grizzle2005,
}

impl ControllerKind {
    /// The kind's name in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Featherstone2017 => "featherstone-2017",
            ControllerKind::Lqr => "lqr",
            ControllerKind::Azad2016 => "azad-2016",
            ControllerKind::Grizzle2005 => "grizzle-2005",
        }
    }
}

/// Keys of kind `"lqr"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrSpec {
    /// Diagonal of Q over (q1..qn, q̇1..q̇n) (default all 1).
    #[serde(default)]
    pub q_weights: Option<Vec<f64>>,
    /// Diagonal of R over τ2..τn (default all 1).
    #[serde(default)]
    pub r_weights: Option<Vec<f64>>,
    /// Points of the gain schedule over the q2 command's range (default 33).
    #[serde(default)]
    pub schedule_points: Option<usize>,
}

/// Keys of kind `"azad-2016"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Azad2016Spec {
    /// The four poles (default `"-7,-7,-7,-7"`).
    #[serde(default)]
    pub poles: Option<String>,
}

/// Keys of kind `"grizzle-2005"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grizzle2005Spec {
    /// The three output poles (rad/s, default [-7, -7, -7]).
    #[serde(default)]
    pub poles: Option<[f64; 3]>,
    /// The zero-dynamics pole -K_z (rad/s, default -7).
    #[serde(default)]
    pub zero_dynamics_pole: Option<f64>,
}

fn default_motion_poles() -> String {
    "-20,-20".into()
}

/// When gains are computed.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum GainsSpec {
    /// Every tick from the current configuration.
    #[default]
    EveryTick,
    /// Once, at the initial configuration.
    Fixed,
}

/// The acausal filter.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSpec {
    /// Which filter.
    #[serde(default)]
    pub kind: FilterKind,
    /// Its time constant (s); default: the controller model's Tc at the initial configuration.
    #[serde(default)]
    pub Tc: Option<f64>,
    /// A factor on Tc (Fig 6: 0.8, 1.0, 1.2).
    #[serde(default = "one")]
    pub Tc_scale: f64,
    /// Look-ahead of the online filter (s); default 4 Tc.
    #[serde(default)]
    pub horizon: Option<f64>,
    /// Sample period of the online filter (s); default the servo period, or 1 ms.
    #[serde(default)]
    pub dt: Option<f64>,
}
fn one() -> f64 {
    1.0
}
impl Default for FilterSpec {
    fn default() -> Self {
        FilterSpec {
            kind: FilterKind::Exact,
            Tc: None,
            Tc_scale: 1.0,
            horizon: None,
            dt: None,
        }
    }
}

pub use tiptoe_core::plan::FilterKind;

/// Redefine y2 at a time.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Redefine {
    /// When (s).
    pub at: f64,
    /// The new direction W over q2..qn.
    pub y2: Vec<f64>,
    /// Spread the change over this long (s), mixing the old and the new controllers' torques (beyond
    /// the paper); 0 switches at once, as the paper did.
    #[serde(default)]
    pub blend: f64,
}

/// The initial state.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// q1..qn (default: the commands' initial values, q1 = 0).
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// q̇1..q̇n (default 0).
    #[serde(default)]
    pub qd: Option<Vec<f64>>,
    /// Replace q1 by the angle that puts the CoM above the support.
    #[serde(default)]
    pub balanced: bool,
}

/// One coordinate's command.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandEntry {
    /// `y2`, `y3`, ... (`y3` is the first y3 coordinate, `y4` the second, ...).
    pub coordinate: String,
    /// Value before the first segment.
    #[serde(default)]
    pub initial: f64,
    /// The segments.
    #[serde(default)]
    pub segments: Vec<Segment>,
}

/// The servo between controller and robot.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// `"continuous"` (the controller evaluated at every integrator stage) or `"sampled"`.
    #[serde(default)]
    pub mode: ServoMode,
    /// Sample rate (Hz) of sampled-data control.
    #[serde(default)]
    pub rate: Option<f64>,
    /// Delay between sampling and applying the output (s); §5.5: a full period.
    #[serde(default)]
    pub delay: f64,
    /// What the actuators hold before the first delayed output arrives: `"hold"` (the first tick's
    /// output, as if the loop had been running before the start; the default) or `"zero"` (Simulink's
    /// Transport Delay with initial output 0). See `tiptoe_sim::servo`.
    #[serde(default)]
    pub before_first_output: FirstOutput,
}
impl Default for ServoSpec {
    fn default() -> Self {
        ServoSpec {
            mode: ServoMode::Continuous,
            rate: None,
            delay: 0.0,
            before_first_output: FirstOutput::Hold,
        }
    }
}

/// What a sampled servo's actuators hold before the first delayed output arrives.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum FirstOutput {
    /// The first tick's output.
    #[default]
    Hold,
    /// Zero torque.
    Zero,
}

/// Servo mode.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum ServoMode {
    /// Continuous control.
    #[default]
    Continuous,
    /// Sampled-data control with zero-order hold.
    Sampled,
}

/// Sensor errors.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// RMS of white Gaussian noise on the q̇1 reading (deg/s); its integral goes into q1 (§5.5).
    #[serde(default)]
    pub qd1_noise_rms: f64,
    /// Draws of that noise per second (Hz), held between draws; default: one per servo tick. Its
    /// one-sided density is `qd1_noise_rms · √(2 / noise_rate)` (°/s/√Hz) over `noise_rate / 2` Hz.
    #[serde(default)]
    pub noise_rate: Option<f64>,
    /// Constant error of the q1 reading (rad), e.g. IMU drift (§5.3).
    #[serde(default)]
    pub q1_bias: f64,
    /// Seed of the noise (ChaCha8).
    #[serde(default)]
    pub seed: u64,
}

/// A torque limit: τ within `-damping q̇ ± max_torque`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// The joint (2..n).
    pub joint: usize,
    /// Stall torque (N m).
    pub max_torque: f64,
    /// Speed-dependent part (N m s/rad); §5.5: 2.
    #[serde(default)]
    pub damping: f64,
}

/// Fall criteria.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallSpec {
    /// Largest angle of the CoM from the vertical through the support (rad).
    #[serde(default = "default_lean")]
    pub max_lean: f64,
    /// A body's origin or tip going below the ground (y < 0) is a fall.
    #[serde(default = "yes")]
    pub ground: bool,
}
fn default_lean() -> f64 {
    1.2
}
fn yes() -> bool {
    true
}
impl Default for FallSpec {
    fn default() -> Self {
        FallSpec {
            max_lean: 1.2,
            ground: true,
        }
    }
}

/// A variant: a label and keys overriding the base scenario.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSpec {
    /// Label used in plots and tables.
    pub label: String,
    /// Keys to override, as a table shaped like the scenario (e.g. `set.controller.filter.Tc_scale = 0.8`).
    #[serde(default)]
    pub set: toml::Table,
}

/// A command size the paper does not give, inferred from a number it states: the value chosen so that our
/// run reproduces `fitted_to`; the scenario's other claims are then predictions of that choice.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inferred {
    /// The unknown, e.g. "height of the 20 rad/s fast ramp".
    pub quantity: String,
    /// The inferred value as written in the commands, e.g. "1.31 rad".
    pub value: String,
    /// The paper's number it was fitted to, e.g. "Fig 7: the wrong-way spike of about 4 rad".
    pub fitted_to: String,
    /// How it was found and what it predicts.
    #[serde(default)]
    pub note: String,
}

/// A number the paper states, and how to measure ours.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperClaim {
    /// What is measured, in words.
    pub quantity: String,
    /// The paper's value as it states it (e.g. "0.09 rad", "about 9 × 40 N m").
    pub paper: String,
    /// The paper's value as a number, if it has one.
    #[serde(default)]
    pub value: Option<f64>,
    /// Which variant (label) to measure; default the first.
    #[serde(default)]
    pub variant: Option<String>,
    /// Several variants to measure the same way (e.g. one per noise seed): ours is their mean, and the
    /// spread over them is reported. Exclusive with `variant`.
    #[serde(default)]
    pub variants: Vec<String>,
    /// How to measure.
    pub metric: crate::metrics::Metric,
    /// Factor from the metric's SI value to the unit shown (1000 for a delay in ms); default 1.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Unit of our number as the paper states it (after `scale`).
    #[serde(default)]
    pub unit: String,
    /// The values of ours (in `unit`) that agree with the paper's statement at its stated precision,
    /// e.g. [0.085, 0.095] for "0.09 rad"; either end may be ±inf (TOML `inf`). Without it the claim
    /// has no number to agree with (a comparison we add).
    #[serde(default)]
    pub agree: Option<[f64; 2]>,
    /// Why ours may differ from the paper's, when it is outside `agree`: the verdict is then ≈ with
    /// this reason instead of ✗.
    #[serde(default)]
    pub reason: Option<crate::report::Reason>,
    /// This claim's number was used to infer one of the paper's unknown command sizes: it agrees by
    /// construction, and says so.
    #[serde(default)]
    pub fitted: bool,
    /// Explanation of a difference, or of how the measurement is made.
    #[serde(default)]
    pub note: String,
}

/// A number of one's own to measure on the run (`[[metric]]`): any kind of [`crate::metrics::Metric`]
/// that the paper's claims use, with an optional bound of one's own, reported as within it or not. It
/// quotes no paper: it has no paper value and no agreement verdict.
///
/// ```toml
/// [[metric]]
/// name = "overshoot_after_step"     # the key in metrics.json
/// description = "overshoot of q2 past the 1 rad step"
/// metric = { kind = "overshoot", signal = "q2", from = 1.0, to = 2.5, target = 1.0 }
/// unit = "rad"
/// bound = [0.0, 0.05]               # optional: within it passes, outside fails
/// ```
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserMetric {
    /// Its name, unique in the scenario (the key of its value in metrics.json).
    pub name: String,
    /// What it measures, in words (default: the metric's own description, e.g. `max of q2`).
    #[serde(default)]
    pub description: Option<String>,
    /// How to measure.
    pub metric: crate::metrics::Metric,
    /// The variants (labels) to measure it on, each separately; default every variant.
    #[serde(default)]
    pub variants: Vec<String>,
    /// Factor from the metric's SI value to the unit shown (1000 for a time in ms); default 1.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Unit of the value (after `scale`).
    #[serde(default)]
    pub unit: String,
    /// The values (in `unit`, after `scale`) that pass, `[low, high]`; either end may be ±inf (TOML
    /// `inf`). Without it the value is reported alone.
    #[serde(default)]
    pub bound: Option<[f64; 2]>,
}

impl UserMetric {
    /// Its description: the one given, else the metric's own.
    pub fn description(&self) -> String {
        self.description
            .clone()
            .unwrap_or_else(|| self.metric.describe())
    }
}

/// Each `[[metric]]` table of a parsed file, deserialised on its own, so that an error names the
/// table by index and name (`metric[1] ("peak"): metric.kind: unknown kind "pek"; the kinds are ...`).
fn check_user_metric_tables(file: &Path, raw: &toml::Value) -> Result<(), ScenarioError> {
    let Some(list) = raw.get("metric") else {
        return Ok(());
    };
    let err = |key: String, reason: String| ScenarioError {
        file: file.display().to_string(),
        key: format!("{key}: "),
        reason,
    };
    let Some(list) = list.as_array() else {
        return Err(err(
            "metric".into(),
            "must be an array of tables, `[[metric]]`".into(),
        ));
    };
    for (k, table) in list.iter().enumerate() {
        let name = table.get("name").and_then(|n| n.as_str());
        let key = match name {
            Some(n) => format!("metric[{k}] ({n:?})"),
            None => format!("metric[{k}]"),
        };
        if let Some(kind) = table.get("metric").and_then(|m| m.get("kind")) {
            let known = kind
                .as_str()
                .is_some_and(|k| crate::metrics::Metric::KINDS.contains(&k));
            if !known {
                return Err(err(
                    format!("{key}.metric.kind"),
                    format!(
                        "unknown kind {kind}; the kinds are {}",
                        crate::metrics::Metric::KINDS.join(", ")
                    ),
                ));
            }
        }
        table
            .clone()
            .try_into::<UserMetric>()
            .map_err(|e| err(key, e.to_string().trim_end().replace('\n', " ")))?;
    }
    Ok(())
}

/// A figure to draw.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// File name (without extension).
    pub name: String,
    /// Title.
    #[serde(default)]
    pub title: String,
    /// Panels, top to bottom.
    pub panel: Vec<PanelSpec>,
    /// Width on paper (in); default 9 in (900 pixels at 100 dpi). A two-column paper's text is
    /// about 7 in wide, one column about 3.4 in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_in: Option<f64>,
    /// Height on paper of the whole figure, title included (in); default 0.34 in + 2.6 in per panel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_in: Option<f64>,
    /// Resolution of the PNG (pixels per inch, at least 50); default 100. Text, lines and margins
    /// keep their size on paper: at 300 dpi they are three times as many pixels as at 100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dpi: Option<f64>,
    /// Which files: `"png"`, `"svg"` (default both).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formats: Option<Vec<String>>,
}

impl PlotSpec {
    /// The size on paper this plot asks for (all `None` for none).
    pub fn paper(&self) -> crate::plot::PaperSize {
        crate::plot::PaperSize {
            width_in: self.width_in,
            height_in: self.height_in,
            dpi: self.dpi,
        }
    }
}

/// One panel.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PanelSpec {
    /// Panel title, e.g. "(a)".
    #[serde(default)]
    pub title: Option<String>,
    /// Y axis label.
    #[serde(default)]
    pub y_label: String,
    /// Time window (s).
    #[serde(default)]
    pub x_range: Option<[f64; 2]>,
    /// Y range.
    #[serde(default)]
    pub y_range: Option<[f64; 2]>,
    /// Curves.
    pub series: Vec<SeriesSpec>,
}

/// One curve: a trajectory column, from one variant or from each.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSpec {
    /// Column name in trajectory.csv.
    pub signal: String,
    /// Legend label (the variant's label is appended when drawn for each variant).
    #[serde(default)]
    pub label: Option<String>,
    /// `"all"` (one curve per variant, the default), `"first"`, or a variant's label.
    #[serde(default)]
    pub variant: Option<String>,
    /// `"solid"`, `"dashed"` or `"dotted"`.
    #[serde(default)]
    pub style: Option<String>,
    /// A 0/1 column: highlight the curve where it is 1 (e.g. `sat2`).
    #[serde(default)]
    pub highlight: Option<String>,
}

/// One fully resolved, validated variant of a scenario: what the simulator runs.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario file.
    pub file: PathBuf,
    /// Variant label ("" when the scenario has no variants).
    pub label: String,
    /// The resolved file contents (written beside the results).
    pub spec: ScenarioFile,
    /// The simulated robot.
    pub robot: Model,
    /// The controller's model.
    pub controller_model: Model,
    /// Balance poles.
    pub poles: Option<PoleSet>,
    /// Feedforward zeros.
    pub zeros: ZeroSet,
    /// Motion controller gains.
    pub motion: MotionGains,
    /// Commands per y-coordinate (index 0 = y2), all present.
    pub commands: Vec<Command>,
    /// The command specs as resolved (index 0 = y2).
    pub command_specs: Vec<CommandSpec>,
    /// The keys set from outside the file (`--set`, a sweep's parameters), in the order applied; they
    /// are already part of `spec`.
    pub overrides: Vec<Override>,
}

/// A scenario file with all its variants resolved.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    /// The file.
    pub file: PathBuf,
    /// The base file (with the variants, claims and plots).
    pub base: ScenarioFile,
    /// One per variant (or one, unlabelled).
    pub variants: Vec<Scenario>,
}

fn deep_merge(base: &mut toml::Value, over: &toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(bv) if bv.is_table() && v.is_table() => deep_merge(bv, v),
                    _ => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

/// A scenario file read and parsed but not yet resolved: the source from which variants are resolved,
/// with or without overrides, as often as needed (a sweep resolves one per run).
#[derive(Debug, Clone)]
pub struct ScenarioSource {
    /// The file.
    pub file: PathBuf,
    /// The file as parsed, before any variant or override.
    pub base: ScenarioFile,
    raw: toml::Value,
}

impl ScenarioSource {
    /// Read and parse a scenario file (serde's errors carry the line and column).
    pub fn read(path: impl AsRef<Path>) -> Result<ScenarioSource, ScenarioError> {
        let path = path.as_ref();
        let text = crate::bundled::read_to_string(path).map_err(|e| ScenarioError {
            file: path.display().to_string(),
            key: String::new(),
            reason: format!("cannot read the scenario: {e}"),
        })?;
        ScenarioSource::from_text(path, &text)
    }

    /// Parse a scenario's text; `path` is where it lives (model files are relative to it).
    pub fn from_text(path: impl AsRef<Path>, text: &str) -> Result<ScenarioSource, ScenarioError> {
        let path = path.as_ref();
        let err = |reason: String| ScenarioError {
            file: path.display().to_string(),
            key: String::new(),
            reason,
        };
        // the [[metric]] tables one by one first, so that an error names the table
        if let Ok(raw) = toml::from_str::<toml::Value>(text) {
            check_user_metric_tables(path, &raw)?;
        }
        // deserialise from the text first: serde's errors then carry the line and column
        let base: ScenarioFile =
            toml::from_str(text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        let raw: toml::Value = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        Ok(ScenarioSource {
            file: path.to_path_buf(),
            base,
            raw,
        })
    }

    /// The variants' labels (empty when the scenario has none).
    pub fn labels(&self) -> Vec<String> {
        self.base.variant.iter().map(|v| v.label.clone()).collect()
    }

    fn err(&self, key: &str, reason: String) -> ScenarioError {
        ScenarioError {
            file: self.file.display().to_string(),
            key: if key.is_empty() {
                String::new()
            } else {
                format!("{key}: ")
            },
            reason,
        }
    }

    /// The file with one variant's `set` merged (`None`: the base alone) and then the overrides,
    /// deserialised. A failure names the variant, or the first override after which the file no longer
    /// fits the scenario's schema.
    fn merged(
        &self,
        variant: Option<&VariantSpec>,
        overrides: &[Override],
    ) -> Result<ScenarioFile, ScenarioError> {
        let mut merged = self.raw.clone();
        let vtag = match variant {
            Some(v) => {
                if let toml::Value::Table(t) = &mut merged {
                    t.remove("variant");
                }
                deep_merge(&mut merged, &toml::Value::Table(v.set.clone()));
                format!("variant {:?}", v.label)
            }
            None => String::new(),
        };
        let fits = |doc: toml::Value| doc.try_into::<ScenarioFile>();
        let unfit = |e: toml::de::Error| e.to_string().trim_end().replace('\n', " ");
        let before = merged.clone();
        for o in overrides {
            o.apply(&mut merged)
                .map_err(|e| self.err(&vtag, format!("--set {o}: {}", e.reason)))?;
        }
        fits(merged).map_err(|e| {
            // blame the variant's `set` (the file itself fitted), or the first override after which
            // the file no longer fits
            if let Err(e) = fits(before.clone()) {
                return self.err(
                    &vtag,
                    format!("its `set` does not fit the scenario: {}", unfit(e)),
                );
            }
            let mut replay = before;
            for o in overrides {
                // these applied once already, so they apply again
                let _ = o.apply(&mut replay);
                if let Err(e) = fits(replay.clone()) {
                    return self.err(
                        &vtag,
                        format!("--set {o}: does not fit the scenario: {}", unfit(e)),
                    );
                }
            }
            self.err(&vtag, unfit(e))
        })
    }

    /// Resolve one variant (by label; `None`: the first, or the scenario itself when it has no variants)
    /// with the overrides applied on top of it.
    pub fn variant(
        &self,
        label: Option<&str>,
        overrides: &[Override],
    ) -> Result<Scenario, ScenarioError> {
        let v =
            match label {
                None => self.base.variant.first(),
                Some(l) => Some(self.base.variant.iter().find(|v| v.label == l).ok_or_else(
                    || {
                        self.err(
                            "variant",
                            format!(
                                "no variant is labelled {l:?}; the labels are {:?}",
                                self.labels()
                            ),
                        )
                    },
                )?),
            };
        let mut spec = self.merged(v, overrides)?;
        spec.paper.clear();
        spec.metric.clear();
        spec.inferred.clear();
        spec.plot.clear();
        spec.snapshots.clear();
        spec.animation.clear();
        spec.variant.clear();
        let label = v.map(|v| v.label.as_str()).unwrap_or("");
        let mut s = Scenario::resolve(&self.file, label, spec)?;
        s.overrides = overrides.to_vec();
        Ok(s)
    }

    /// Resolve and validate every variant, with the overrides applied on top of each; nothing runs yet.
    pub fn resolve(&self, overrides: &[Override]) -> Result<ScenarioSet, ScenarioError> {
        // the base too, so that its name, claims and plots see what the variants see
        let mut base = self.merged(None, overrides)?;
        base.variant = self.base.variant.clone();
        let mut variants = Vec::new();
        if base.variant.is_empty() {
            let mut s = Scenario::resolve(&self.file, "", base.clone())?;
            s.overrides = overrides.to_vec();
            variants.push(s);
        } else {
            for v in &base.variant {
                variants.push(self.variant(Some(&v.label), overrides)?);
            }
        }
        let labels: Vec<&str> = variants.iter().map(|v| v.label.as_str()).collect();
        let fname = self.file.display().to_string();
        for (k, a) in base.animation.iter().enumerate() {
            check_animation(&fname, k, a, &labels)?;
        }
        for (k, c) in base.paper.iter().enumerate() {
            if c.variant.is_some() && !c.variants.is_empty() {
                return Err(self.err(
                    &format!("paper[{k}].variants"),
                    "give either `variant` or `variants`, not both".into(),
                ));
            }
            for l in c.variant.iter().chain(&c.variants) {
                if !labels.contains(&l.as_str()) {
                    return Err(self.err(
                        &format!("paper[{k}].variant"),
                        format!("no variant is labelled {l:?}; the labels are {labels:?}"),
                    ));
                }
            }
            if let Some([lo, hi]) = c.agree {
                if lo.is_nan() || hi.is_nan() || lo > hi {
                    return Err(self.err(
                        &format!("paper[{k}].agree"),
                        format!("[{lo}, {hi}] is not an interval (need low <= high)"),
                    ));
                }
            }
            if c.scale.is_some_and(|x| !x.is_finite() || x == 0.0) {
                return Err(self.err(
                    &format!("paper[{k}].scale"),
                    "must be finite and non-zero".into(),
                ));
            }
        }
        let set = ScenarioSet {
            file: self.file.clone(),
            base,
            variants,
        };
        crate::checks::check_set(&set)?;
        Ok(set)
    }
}

impl ScenarioSet {
    /// Read, merge the variants, resolve and validate everything; nothing runs yet.
    pub fn load(path: impl AsRef<Path>) -> Result<ScenarioSet, ScenarioError> {
        ScenarioSet::load_with(path, &[])
    }

    /// [`ScenarioSet::load`] with overrides applied on top of every variant (see [`crate::overrides`]).
    pub fn load_with(
        path: impl AsRef<Path>,
        overrides: &[Override],
    ) -> Result<ScenarioSet, ScenarioError> {
        ScenarioSource::read(path)?.resolve(overrides)
    }
}

/// `base` with the body changes applied; an error is (key, reason), the key under `key` (e.g.
/// `controller_model.change[0].body`). No change: `base` itself.
fn with_changes(
    base: &Model,
    changes: &[BodyChange],
    key: &str,
    suffix: &str,
    fname: &str,
) -> Result<Model, (String, String)> {
    if changes.is_empty() {
        return Ok(base.clone());
    }
    let mut bodies = base.body_specs();
    for (k, ch) in changes.iter().enumerate() {
        let key = format!("{key}[{k}]");
        let b = bodies
            .iter_mut()
            .find(|b| b.name == ch.body)
            .ok_or_else(|| {
                (
                    format!("{key}.body"),
                    format!(
                        "the model has no body {:?}; it has {}",
                        ch.body,
                        base.body_specs()
                            .iter()
                            .map(|b| format!("{:?}", b.name))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
        if let Some(m) = ch.mass {
            b.mass = m;
        }
        if let Some(c) = ch.com {
            b.com = c;
        }
        if let Some(i) = ch.inertia {
            b.inertia = i;
        }
        if let (Some(i), Some(r)) = (ch.inertia, ch.radius_of_gyration) {
            return Err((
                format!("{key}.radius_of_gyration"),
                format!(
                    "both `inertia` = {i} kg m² and `radius_of_gyration` = {r} m are given; each \
                     sets the inertia, so give one"
                ),
            ));
        }
        if let Some(r) = ch.radius_of_gyration {
            if !(r.is_finite() && r >= 0.0) {
                return Err((
                    format!("{key}.radius_of_gyration"),
                    format!("must be ≥ 0 m, got {r}"),
                ));
            }
            b.inertia = b.mass * r * r;
        }
    }
    let root = key.split('.').next().unwrap_or(key);
    Model::new(
        &format!("{}{suffix}", base.name),
        base.gravity,
        &bodies,
        &format!("{fname} [{root}]"),
    )
    .map_err(|e| (root.to_string(), e.to_string()))
}

/// An `[[animation]]` entry's keys: a known variant, settings in range, known formats.
fn check_animation(
    file: &str,
    k: usize,
    a: &AnimationSpec,
    labels: &[&str],
) -> Result<(), ScenarioError> {
    let err = |key: &str, reason: String| ScenarioError {
        file: file.to_string(),
        key: format!("animation[{k}].{key}: "),
        reason,
    };
    if let Some(l) = &a.variant {
        if !labels.contains(&l.as_str()) {
            return Err(err(
                "variant",
                format!("no variant is labelled {l:?}; the labels are {labels:?}"),
            ));
        }
    }
    let d = crate::animate::AnimationSettings::default();
    let [width, height] = a.size.unwrap_or([d.width, d.height]);
    let settings = crate::animate::AnimationSettings {
        fps: a.fps.unwrap_or(d.fps),
        speed: a.speed.unwrap_or(d.speed),
        width,
        height,
    };
    settings.check().map_err(|e| match e {
        crate::animate::AnimationError::Setting { key, reason } => err(
            if matches!(key, "width" | "height") {
                "size"
            } else {
                key
            },
            reason,
        ),
        other => err("", other.to_string()),
    })?;
    for f in a.formats.iter().flatten() {
        if !crate::runner::ANIMATION_FORMATS.contains(&f.as_str()) {
            return Err(err(
                "formats",
                format!("unknown format {f:?}: use \"gif\", \"html\" or \"svg\""),
            ));
        }
    }
    Ok(())
}

impl Scenario {
    fn resolve(path: &Path, label: &str, spec: ScenarioFile) -> Result<Scenario, ScenarioError> {
        let fname = path.display().to_string();
        let vtag = if label.is_empty() {
            String::new()
        } else {
            format!("variant {label:?}: ")
        };
        let err = |key: &str, reason: String| ScenarioError {
            file: fname.clone(),
            key: format!("{vtag}{key}: "),
            reason,
        };
        let dir = path.parent().unwrap_or(Path::new("."));
        let robot_path = dir.join(&spec.model);
        if !crate::bundled::exists(&robot_path) {
            return Err(err(
                "model",
                format!(
                    "the model file {} does not exist, nor is it one of the models built into tiptoe ({})",
                    robot_path.display(),
                    crate::bundled::list("models")
                ),
            ));
        }
        // the model file is what the controller believes unless told otherwise; `[robot] change` makes
        // the simulated robot differ from it
        let nominal =
            crate::bundled::load_model(&robot_path).map_err(|e| err("model", e.to_string()))?;
        let robot = with_changes(&nominal, &spec.robot.change, "robot.change", "", &fname)
            .map_err(|(k, r)| err(&k, r))?;
        let controller_model = match &spec.controller_model {
            None => nominal.clone(),
            Some(cm) => {
                let base = match &cm.file {
                    None => nominal.clone(),
                    Some(f) => {
                        let p = dir.join(f);
                        if !crate::bundled::exists(&p) {
                            return Err(err(
                                "controller_model.file",
                                format!(
                                    "the model file {} does not exist, nor is it one of the models built into tiptoe ({})",
                                    p.display(),
                                    crate::bundled::list("models")
                                ),
                            ));
                        }
                        crate::bundled::load_model(&p)
                            .map_err(|e| err("controller_model.file", e.to_string()))?
                    }
                };
                with_changes(
                    &base,
                    &cm.change,
                    "controller_model.change",
                    " (controller's model)",
                    &fname,
                )
                .map_err(|(k, r)| err(&k, r))?
            }
        };
        if controller_model.dof() != robot.dof() {
            return Err(err(
                "controller_model",
                format!(
                    "has {} joints, the robot {}",
                    controller_model.dof(),
                    robot.dof()
                ),
            ));
        }
        let n = robot.dof();
        if n < 2 {
            return Err(err("model", "the robot has no actuated joint".into()));
        }
        let t = &spec.time;
        if !(t.start.is_finite() && t.end.is_finite() && t.end > t.start) {
            return Err(err(
                "time",
                format!(
                    "needs start < end, got start = {}, end = {}",
                    t.start, t.end
                ),
            ));
        }
        if !(t.output_dt > 0.0 && t.output_dt.is_finite()) {
            return Err(err(
                "time.output_dt",
                format!("must be positive, got {}", t.output_dt),
            ));
        }
        let ig = &spec.integrator;
        if !(ig.rel_tol > 0.0
            && ig.abs_tol > 0.0
            && ig.rel_tol.is_finite()
            && ig.abs_tol.is_finite())
        {
            return Err(err("integrator", "tolerances must be positive".into()));
        }
        let c = &spec.controller;
        // each kind's own keys only with that kind
        for (key, given, owner) in [
            ("controller.lqr", c.lqr.is_some(), ControllerKind::Lqr),
            (
                "controller.azad-2016",
                c.azad_2016.is_some(),
                ControllerKind::Azad2016,
            ),
            (
                "controller.grizzle-2005",
                c.grizzle_2005.is_some(),
                ControllerKind::Grizzle2005,
            ),
        ] {
            if given && c.kind != owner {
                return Err(err(
                    key,
                    format!(
                        "these are the keys of kind = \"{}\", but the controller's kind is \"{}\"",
                        owner.name(),
                        c.kind.name()
                    ),
                ));
            }
        }
        let poles = match (c.poles.trim().is_empty(), c.kind) {
            (true, ControllerKind::Featherstone2017) => {
                return Err(err(
                    "controller.poles",
                    "the paper's controller (kind = \"featherstone-2017\", the default) needs its four \
                     balance poles, e.g. poles = \"-1/Tc,-20,-20,-20\""
                        .into(),
                ))
            }
            (true, _) => None,
            (false, _) => Some(
                PoleSet::parse(&c.poles).map_err(|e| err("controller.poles", e.to_string()))?,
            ),
        };
        let zeros = if c.zeros.trim().is_empty() {
            ZeroSet::none()
        } else {
            ZeroSet::parse(&c.zeros).map_err(|e| err("controller.zeros", e.to_string()))?
        };
        let motion = MotionGains::parse(&c.motion_poles)
            .map_err(|e| err("controller.motion_poles", e.to_string()))?;
        let check_w = |key: &str, w: &[f64]| -> Result<(), ScenarioError> {
            tiptoe_core::BalanceMotion::new(&robot, w)
                .map(|_| ())
                .map_err(|e| err(key, e.to_string()))
        };
        if let Some(w) = &c.y2 {
            check_w("controller.y2", w)?;
        }
        let mut last = f64::NEG_INFINITY;
        for (k, r) in c.redefine.iter().enumerate() {
            check_w(&format!("controller.redefine[{k}].y2"), &r.y2)?;
            if r.blend.is_nan() || r.blend < 0.0 || r.blend.is_infinite() {
                return Err(err(
                    &format!("controller.redefine[{k}].blend"),
                    format!("must be ≥ 0 s, got {}", r.blend),
                ));
            }
            if !(r.at > last && r.at > t.start && r.at < t.end) {
                return Err(err(
                    &format!("controller.redefine[{k}].at"),
                    format!(
                        "must lie inside the time span, in increasing order; got {}",
                        r.at
                    ),
                ));
            }
            last = r.at;
        }
        let f = &c.filter;
        if let Some(tc) = f.Tc {
            if !(tc > 0.0 && tc.is_finite()) {
                return Err(err(
                    "controller.filter.Tc",
                    format!("must be positive, got {tc}"),
                ));
            }
        }
        if !(f.Tc_scale > 0.0 && f.Tc_scale.is_finite()) {
            return Err(err(
                "controller.filter.Tc_scale",
                format!("must be positive, got {}", f.Tc_scale),
            ));
        }
        for (key, v) in [
            ("controller.filter.horizon", f.horizon),
            ("controller.filter.dt", f.dt),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(err(key, format!("must be positive, got {v}")));
                }
            }
        }
        if let Some(r) = c.imu_drift_rate {
            if !(r.is_finite() && r > 0.0) {
                return Err(err(
                    "controller.imu_drift_rate",
                    format!("must be a positive rate (1/s), got {r}"),
                ));
            }
            if spec.servo.mode != ServoMode::Sampled {
                return Err(err(
                    "controller.imu_drift_rate",
                    "drift compensation updates once per tick: it needs servo.mode = \"sampled\""
                        .into(),
                ));
            }
        }
        if matches!(f.kind, FilterKind::Online | FilterKind::OnlineVarying) {
            let rate = match (spec.servo.mode, spec.servo.rate) {
                (ServoMode::Sampled, Some(r)) => r,
                _ => return Err(err("controller.filter.kind", "the online filter advances once per control tick: it needs servo.mode = \"sampled\" with a rate".into())),
            };
            if let Some(dt) = f.dt {
                if (dt * rate - 1.0).abs() > 1e-9 {
                    return Err(err("controller.filter.dt", format!("the online filter's samples must come once per tick: dt = {dt} s but the servo runs at {rate} Hz")));
                }
            }
        }
        let s = &spec.servo;
        match s.mode {
            ServoMode::Continuous => {
                if s.rate.is_some() || s.delay != 0.0 {
                    return Err(err(
                        "servo",
                        "`rate` and `delay` need mode = \"sampled\"".into(),
                    ));
                }
            }
            ServoMode::Sampled => {
                let rate = s.rate.ok_or_else(|| {
                    err(
                        "servo.rate",
                        "sampled-data control needs a rate (Hz)".into(),
                    )
                })?;
                if !(rate > 0.0 && rate.is_finite()) {
                    return Err(err(
                        "servo.rate",
                        format!("must be a positive number of Hz, got {rate}"),
                    ));
                }
            }
        }
        if !(s.delay >= 0.0 && s.delay.is_finite()) {
            return Err(err(
                "servo.delay",
                format!("must be ≥ 0 s, got {}", s.delay),
            ));
        }
        let se = &spec.sensors;
        if !(se.qd1_noise_rms >= 0.0 && se.qd1_noise_rms.is_finite()) {
            return Err(err(
                "sensors.qd1_noise_rms",
                format!("must be ≥ 0 deg/s, got {}", se.qd1_noise_rms),
            ));
        }
        if se.qd1_noise_rms > 0.0 && s.mode != ServoMode::Sampled {
            return Err(err(
                "sensors.qd1_noise_rms",
                "sensor noise needs sampled-data control (servo.mode = \"sampled\")".into(),
            ));
        }
        if let Some(r) = se.noise_rate {
            if !(r > 0.0 && r.is_finite()) {
                return Err(err(
                    "sensors.noise_rate",
                    format!("must be a positive number of Hz, got {r}"),
                ));
            }
        }
        if !se.q1_bias.is_finite() {
            return Err(err("sensors.q1_bias", "must be finite".into()));
        }
        for (k, a) in spec.actuator.iter().enumerate() {
            if let Some(j) = spec.actuator[..k].iter().position(|b| b.joint == a.joint) {
                return Err(err(
                    &format!("actuator[{k}].joint"),
                    format!(
                        "joint {} already has a limit in actuator[{j}]: give one [[actuator]] per joint",
                        a.joint
                    ),
                ));
            }
            if a.joint < 2 || a.joint > n {
                return Err(err(
                    &format!("actuator[{k}].joint"),
                    format!("must be an actuated joint 2..{n}, got {}", a.joint),
                ));
            }
            if !(a.max_torque >= 0.0 && a.max_torque.is_finite()) {
                return Err(err(
                    &format!("actuator[{k}].max_torque"),
                    format!("must be ≥ 0 N m, got {}", a.max_torque),
                ));
            }
            if !(a.damping >= 0.0 && a.damping.is_finite()) {
                return Err(err(
                    &format!("actuator[{k}].damping"),
                    format!("must be ≥ 0, got {}", a.damping),
                ));
            }
        }
        if spec.fall.max_lean.is_nan() || spec.fall.max_lean <= 0.0 {
            return Err(err("fall.max_lean", "must be positive".into()));
        }
        let coords: Vec<String> = (2..=n).map(|k| format!("y{k}")).collect();
        let mut command_specs: Vec<Option<CommandSpec>> = vec![None; n - 1];
        for (k, ce) in spec.command.iter().enumerate() {
            let idx = coords
                .iter()
                .position(|c| c == &ce.coordinate)
                .ok_or_else(|| {
                    err(
                        &format!("command[{k}].coordinate"),
                        format!(
                            "the robot has no coordinate {:?}; it has {}",
                            ce.coordinate,
                            coords.join(", ")
                        ),
                    )
                })?;
            if command_specs[idx].is_some() {
                return Err(err(
                    &format!("command[{k}].coordinate"),
                    format!("a second command for {:?}", ce.coordinate),
                ));
            }
            command_specs[idx] = Some(CommandSpec {
                initial: ce.initial,
                segments: ce.segments.clone(),
            });
        }
        // a coordinate without a command holds its value in the initial state (0 if none is given)
        let mut y0 = vec![0.0; n - 1];
        if let Some(q) = &spec.initial.q {
            if q.len() == n {
                let w = c.y2.clone().unwrap_or_else(|| {
                    let mut w = vec![0.0; n - 1];
                    w[0] = 1.0;
                    w
                });
                if let Ok(m) = tiptoe_core::BalanceMotion::new(&robot, &w) {
                    m.y_from_qa(&q[1..], &mut y0);
                }
            }
        }
        let mut commands = Vec::new();
        let mut specs = Vec::new();
        for (idx, cs) in command_specs.into_iter().enumerate() {
            let cs = cs.unwrap_or(CommandSpec {
                initial: y0[idx],
                segments: vec![],
            });
            let cmd = cs
                .build()
                .map_err(|e| err(&format!("command {:?}", coords[idx]), e.to_string()))?;
            commands.push(cmd);
            specs.push(cs);
        }
        if let Some(q) = &spec.initial.q {
            robot
                .check_vector("initial.q", q)
                .map_err(|e| err("initial.q", e.to_string()))?;
        }
        if let Some(qd) = &spec.initial.qd {
            robot
                .check_vector("initial.qd", qd)
                .map_err(|e| err("initial.qd", e.to_string()))?;
        }
        Ok(Scenario {
            file: path.to_path_buf(),
            label: label.to_string(),
            spec,
            robot,
            controller_model,
            poles,
            zeros,
            motion,
            commands,
            command_specs: specs,
            overrides: Vec::new(),
        })
    }
}
