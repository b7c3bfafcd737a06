//! The plan a balance controller is given when it is built, as on a robot: the commands of every
//! y-coordinate, the schedule of balance motions W (y2 redefined during the run, §6.1), and the
//! acausal preview filters of §4.2 that turn the commands into the filtered y2f, ẏ3f of Eqs 39 and 48.
//!
//! The commands are given in the y-coordinates in force at each instant: before the first
//! redefinition in those of the initial W, after it in those of the new one (as in the paper's §6.1,
//! where y3 = q2 + q3 is held at 1.5 rad after y2 is redefined as q2 - q3).
//!
//! The filter is linear and time-invariant for constant Tc, so the filtered ẏ3c is the derivative of
//! the filtered y3c: one filter per coordinate serves both.
//!
//! Evaluation ([`Plan::command`], [`Plan::filtered`]) allocates nothing and changes nothing; only
//! [`Plan::tick`] advances the online filters (once per control period).
#![allow(non_snake_case)]

use crate::balance::{balanced_q1, Balance, BalanceMotion};
use crate::command::{Command, CommandBatch, CommandSpec, Segment};
use crate::error::{Error, Result};
use crate::filter::{ExactFilter, GridSettings, StitchedFilter, TcSwitch, VaryingTcFilter};
use crate::model::Model;
use crate::preview::{PreviewSettings, VaryingPreviewFilter};
use crate::preview_bank::PreviewBank;
use crate::signal::Derivs;
use crate::workspace::Workspace;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::sync::Arc;

/// Which acausal filter turns the commands into the filtered signals.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, Default, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// Exact, offline, constant Tc (the paper's §5).
    #[default]
    Exact,
    /// Reverse-time filter integrated with Tc evaluated along the previewed configuration.
    Varying,
    /// The paper's §6.1 approximation: constant Tc (at the initial configuration) for steps and sines, and
    /// for each ramp the values at its two ends, stitched so that q_f is continuous (q̇_f steps).
    Stitched,
    /// The online preview filter a real robot runs, tick by tick.
    Online,
    /// The online preview filter with Tc evaluated at each previewed sample's commanded configuration.
    OnlineVarying,
    /// No filter: u = qc + α1 q̇c + α2 q̈c (Eq 28, Fig 7).
    None,
}

/// How the commands are filtered.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterSettings {
    /// Which filter.
    pub kind: FilterKind,
    /// Its time constant (s); `None`: the controller model's Tc (Eqs 17, 19, 20) at the configuration
    /// commanded at the start, balanced.
    pub Tc: Option<f64>,
    /// A factor on Tc (Fig 6: 0.8, 1.0, 1.2).
    pub Tc_scale: f64,
    /// Look-ahead of the online filters (s); `None`: 4 Tc.
    pub horizon: Option<f64>,
    /// Sample period of the online filters (s): the control period at which [`Plan::tick`] is called.
    pub dt: f64,
}

/// A redefinition of y2 at a time (§6.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Redefinition {
    /// When (s).
    pub at: f64,
    /// The new direction W over q2..qn.
    pub W: Vec<f64>,
}

/// Everything a [`Plan`] is built from.
#[derive(Debug, Clone)]
pub struct PlanSpec {
    /// One command per y-coordinate (index 0 = y2, then y3), in the coordinates in force at each time.
    pub commands: Vec<CommandSpec>,
    /// The balance motion W over q2..qn at the start.
    pub W: Vec<f64>,
    /// Redefinitions of y2, in increasing time.
    pub redefinitions: Vec<Redefinition>,
    /// Start and end of the run (s): the filters are set up over [start, end + horizon].
    pub start: f64,
    /// End of the run (s).
    pub end: f64,
    /// The filter.
    pub filter: FilterSettings,
}

type TcFn = Box<dyn Fn(f64) -> f64 + Send>;

enum Channel {
    Exact(ExactFilter),
    Stitched(StitchedFilter),
    Varying(Box<VaryingTcFilter<TcFn>>),
    /// Channel k of the plan's [`PreviewBank`] (every coordinate's filter, ticked together).
    Online,
    OnlineVarying(Box<VaryingPreviewFilter>),
    Raw,
}

/// The balance motions of a run and when each is in force: what the commands' coordinates mean at t.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSchedule {
    /// `motions[0]` from the start, `motions[k]` from `at[k - 1]` on.
    motions: Vec<BalanceMotion>,
    at: Vec<f64>,
}

impl MotionSchedule {
    /// The schedule of an initial W and its redefinitions (each W checked against the model).
    pub fn new(model: &Model, W: &[f64], redefinitions: &[Redefinition]) -> Result<MotionSchedule> {
        let mut motions = vec![BalanceMotion::new(model, W)?];
        let mut at = Vec::new();
        for r in redefinitions {
            let m = BalanceMotion::new(model, &r.W)?;
            if m.n3() != motions[0].n3() {
                return Err(Error::InvalidState {
                    what: "balance motion".into(),
                    reason: "a redefinition changes the number of y3 coordinates".into(),
                });
            }
            if at.last().is_some_and(|&a| r.at <= a) || !r.at.is_finite() {
                return Err(Error::InvalidState {
                    what: "redefinitions of y2".into(),
                    reason: format!("times must be finite and increasing, got {}", r.at),
                });
            }
            motions.push(m);
            at.push(r.at);
        }
        Ok(MotionSchedule { motions, at })
    }

    /// The number of balance motions (1 + the number of redefinitions).
    pub fn len(&self) -> usize {
        self.motions.len()
    }

    /// Always false: a schedule has at least its initial motion.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The k-th balance motion (0 = the initial one).
    pub fn motion(&self, k: usize) -> &BalanceMotion {
        &self.motions[k]
    }

    /// The time from which motion k is in force (k ≥ 1).
    pub fn start_of(&self, k: usize) -> f64 {
        if k == 0 {
            f64::NEG_INFINITY
        } else {
            self.at[k - 1]
        }
    }

    /// The index of the motion in force at t (a redefinition at `at` is in force from `at` on).
    pub fn index_at(&self, t: f64) -> usize {
        self.at.iter().take_while(|&&a| t >= a).count()
    }

    /// The motion in force at t.
    pub fn at(&self, t: f64) -> &BalanceMotion {
        &self.motions[self.index_at(t)]
    }
}

/// The commands, the balance-motion schedule and the filters of a run (see the module docs).
pub struct Plan {
    commands: Vec<Command>,
    schedule: MotionSchedule,
    /// Tc of the commanded path at a time (for the online varying filter).
    tc_source: Option<TcFn>,
    channels: Vec<Channel>,
    /// The online filters of every coordinate, if the filter is online with a constant Tc, and
    /// scratch for their new far samples, evaluated together (`CommandBatch`).
    online: Option<PreviewBank>,
    far: Vec<f64>,
    /// The batches of the far samples and of [`Plan::commands_at`] (boxed, so that a plan, which a
    /// control law holds inline, keeps its size).
    batches: Box<Batches>,
    Tc_filter: f64,
    horizon: f64,
}

/// A plan's evaluations of all its commands at once: the far samples, and every command at the time
/// of the last [`Plan::commands_at`] (`at`).
struct Batches {
    far: CommandBatch,
    now: CommandBatch,
    at: Vec<Derivs>,
}

impl std::fmt::Debug for Plan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plan")
            .field("commands", &self.commands.len())
            .field("Tc_filter", &self.Tc_filter)
            .field("horizon", &self.horizon)
            .finish_non_exhaustive()
    }
}

/// The balance model's Tc (Eqs 17, 19, 20) at a configuration q2..qn with q1 chosen to balance the robot.
pub fn tc_at(model: &Model, ws: &mut Workspace, motion: &BalanceMotion, qa: &[f64]) -> Result<f64> {
    let n = model.dof();
    let mut q = vec![0.0; n];
    q[1..].copy_from_slice(qa);
    q[0] = balanced_q1(model, ws, &q)?;
    let b = Balance::at(model, ws, motion, &q, &vec![0.0; n])?;
    Ok(b.Tc)
}

/// What the Tc of the commanded path needs: the commands and the motion schedule, and a model.
struct Path {
    model: Model,
    commands: Vec<Command>,
    schedule: MotionSchedule,
}

impl Path {
    fn commanded_qa(&self, t: f64) -> Vec<f64> {
        commanded_qa(&self.commands, &self.schedule, t)
    }

    fn tc_along(&self, ws: &mut Workspace, t: f64) -> Result<f64> {
        tc_at(&self.model, ws, self.schedule.at(t), &self.commanded_qa(t))
    }
}

impl Plan {
    /// Build the commands and filters. `model` is the controller's model (the filters' Tc is its Tc).
    pub fn new(model: &Model, spec: &PlanSpec) -> Result<Plan> {
        let n = model.dof();
        if spec.commands.len() + 1 != n {
            return Err(Error::InvalidState {
                what: "plan".into(),
                reason: format!(
                    "has {} commands; the robot has {} y-coordinates",
                    spec.commands.len(),
                    n - 1
                ),
            });
        }
        let commands: Vec<Command> = spec
            .commands
            .iter()
            .map(|c| c.build())
            .collect::<Result<_>>()?;
        let schedule = MotionSchedule::new(model, &spec.W, &spec.redefinitions)?;
        let path = Arc::new(Path {
            model: model.clone(),
            commands: commands.clone(),
            schedule: schedule.clone(),
        });
        let f = &spec.filter;
        let mut ws = Workspace::new(model);
        let t0 = spec.start;
        let tc0 = match f.Tc {
            Some(tc) => tc,
            None => path.tc_along(&mut ws, t0)?,
        } * f.Tc_scale;
        let horizon = f.horizon.unwrap_or(4.0 * tc0);
        // the Tc of the commanded path, once for every coordinate: evaluated at each previewed sample
        // (online-varying), or tabulated every 2 ms over the run and its preview (varying)
        let tc_source: Option<TcFn> = if f.kind == FilterKind::OnlineVarying {
            let p = path.clone();
            let ws = RefCell::new(Workspace::new(model));
            let scale = f.Tc_scale;
            Some(Box::new(move |t: f64| {
                p.tc_along(&mut ws.borrow_mut(), t)
                    .map_or(f64::NAN, |x| x * scale)
            }))
        } else {
            None
        };
        let (ta, tb, step) = (t0, spec.end + horizon, 2e-3);
        let tc_table: Arc<Vec<f64>> = if f.kind == FilterKind::Varying {
            let m = ((tb - ta) / step).ceil() as usize + 1;
            let mut table = Vec::with_capacity(m);
            for k in 0..m {
                table.push(path.tc_along(&mut ws, ta + k as f64 * step)? * f.Tc_scale);
            }
            Arc::new(table)
        } else {
            Default::default()
        };
        let mut channels = Vec::new();
        for (k, c) in commands.iter().enumerate() {
            channels.push(match f.kind {
                FilterKind::Exact => Channel::Exact(ExactFilter::new(c, tc0)?),
                FilterKind::None => Channel::Raw,
                FilterKind::Stitched => {
                    let segments = &spec.commands[k].segments;
                    let switches = ramp_switches(&path, segments, t0, tc0, f.Tc_scale, &mut ws)?;
                    Channel::Stitched(StitchedFilter::new(c, tc0, &switches)?)
                }
                FilterKind::Online => Channel::Online,
                FilterKind::OnlineVarying => {
                    let mut p = VaryingPreviewFilter::new(f.dt, horizon)?;
                    let tc = |t: f64| tc_source.as_ref().map_or(f64::NAN, |f| f(t));
                    p.prefill(t0, |t| c.value(t), tc)?;
                    Channel::OnlineVarying(Box::new(p))
                }
                FilterKind::Varying => {
                    let table = tc_table.clone();
                    let m = table.len();
                    let tcf: TcFn = Box::new(move |t: f64| {
                        let x = ((t - ta) / step).clamp(0.0, (m - 1) as f64);
                        let k = (x.floor() as usize).min(m - 2);
                        let a = x - k as f64;
                        table[k] * (1.0 - a) + table[k + 1] * a
                    });
                    Channel::Varying(Box::new(VaryingTcFilter::new(
                        c,
                        tcf,
                        GridSettings {
                            t_start: ta,
                            t_end: tb,
                            dt: 1e-3,
                        },
                    )?))
                }
            });
        }
        let online = if f.kind == FilterKind::Online {
            let mut bank = PreviewBank::new(
                PreviewSettings {
                    dt: f.dt,
                    Tc: tc0,
                    horizon: Some(horizon),
                },
                commands.len(),
            )?;
            bank.prefill(t0, |k, t| commands[k].value(t));
            Some(bank)
        } else {
            None
        };
        Ok(Plan {
            far: vec![0.0; commands.len()],
            batches: Box::new(Batches {
                far: CommandBatch::new(commands.len()),
                now: CommandBatch::new(commands.len()),
                at: vec![Derivs::NAN; commands.len()],
            }),
            commands,
            schedule,
            tc_source,
            channels,
            online,
            Tc_filter: tc0,
            horizon,
        })
    }

    /// The number of y-coordinates (n - 1).
    pub fn len(&self) -> usize {
        self.commands.len()
    }

    /// Always false: a plan commands at least y2.
    pub fn is_empty(&self) -> bool {
        self.commands.is_empty()
    }

    /// The command of coordinate k (0 = y2) at t.
    pub fn command(&self, k: usize, t: f64) -> Derivs {
        self.commands[k].eval(t)
    }

    /// The commands of coordinates `from` on at t: [`Plan::command`]`(k, t)` for k = `from` ..
    /// [`Plan::len`], for a caller that needs them all at once (the paper's controller's y3 commands,
    /// each control period, where there are 8 or more). Where 8 or more of them are in a sinusoid at
    /// t ([`crate::trig::BATCH_FROM`]), the sinusoids' sines and cosines come from one batch
    /// ([`crate::trig::sin_cos_into`]), within one unit in the last place of the C library's that
    /// `command` calls, so the results are within a few units in the last place of the sinusoids'
    /// terms; otherwise they are `command`'s, bit for bit. No allocation. Panics if `from` > `len()`.
    pub fn commands_at(&mut self, t: f64, from: usize) -> &[Derivs] {
        assert!(
            from <= self.commands.len(),
            "commands_at: from {from} > len()"
        );
        let b = &mut *self.batches;
        b.now.evals(&self.commands, from, t, &mut b.at[from..]);
        &b.at[from..]
    }

    /// The value alone of coordinate k's command at t ([`Command::value`]: `command(k, t).q`, bit for
    /// bit).
    pub fn command_value(&self, k: usize, t: f64) -> f64 {
        self.commands[k].value(t)
    }

    /// The commands.
    pub fn commands(&self) -> &[Command] {
        &self.commands
    }

    /// The filtered signal of coordinate k at t (the command itself without a filter). For the online
    /// filters, the value at their current sample (t is ignored).
    pub fn filtered(&self, k: usize, t: f64) -> Derivs {
        match &self.channels[k] {
            Channel::Exact(f) => f.eval(t),
            Channel::Stitched(f) => f.eval(t),
            Channel::Varying(f) => f.eval(t),
            Channel::Online => self.online.as_ref().map_or(Derivs::NAN, |b| b.output(k)),
            Channel::OnlineVarying(p) => p.output(),
            Channel::Raw => self.commands[k].eval(t),
        }
    }

    /// Advance the online filters by one sample (nothing for the others).
    pub fn tick(&mut self) {
        if let Some(bank) = &mut self.online {
            let t = bank.next_sample_time();
            self.batches.far.values(&self.commands, t, &mut self.far);
            bank.tick(&self.far);
        }
        let mut tc_far = None;
        for (c, ch) in self.commands.iter().zip(self.channels.iter_mut()) {
            if let Channel::OnlineVarying(p) = ch {
                let t = p.next_sample_time();
                // one Tc per tick serves every coordinate; a Tc that does not exist there (c_y ≤ 0)
                // keeps the previous one
                let tc = *tc_far
                    .get_or_insert_with(|| self.tc_source.as_ref().map_or(f64::NAN, |f| f(t)));
                let _ = p.tick(c.value(t), tc);
            }
        }
    }

    /// The balance motions and when each is in force.
    pub fn schedule(&self) -> &MotionSchedule {
        &self.schedule
    }

    /// The filter's (constant) time constant, or its value at the start for a varying one (s).
    pub fn Tc_filter(&self) -> f64 {
        self.Tc_filter
    }

    /// The preview horizon (s).
    pub fn horizon(&self) -> f64 {
        self.horizon
    }
}

/// The commanded actuated-joint configuration q2..qn at time t (q_a = G y_c), for a plan's commands
/// and balance motions.
pub fn commanded_qa(commands: &[Command], schedule: &MotionSchedule, t: f64) -> Vec<f64> {
    let y: Vec<f64> = commands.iter().map(|c| c.value(t)).collect();
    let mut qa = vec![0.0; y.len()];
    schedule.at(t).qa_from_y(&y, &mut qa);
    qa
}

/// The Tc switches of the paper's §6.1 stitching for one coordinate: before each ramp (from the end of
/// the previous segment) the Tc of the ramp's start configuration, from its midpoint the Tc of its end
/// configuration, and the constant `tc0` again from the next non-ramp segment on. Where exactly the paper
/// stitched is not stated; these switch times are our choice.
fn ramp_switches(
    path: &Path,
    segments: &[Segment],
    start: f64,
    tc0: f64,
    scale: f64,
    ws: &mut Workspace,
) -> Result<Vec<TcSwitch>> {
    let mut out: Vec<TcSwitch> = Vec::new();
    let mut prev_end = start;
    let model = &path.model;
    for seg in segments {
        let (a, d) = (seg.at(), seg.duration());
        let is_ramp = matches!(seg, Segment::Ramp { .. } | Segment::RampTo { .. }) && d > 0.0;
        if is_ramp {
            let before = prev_end.max(a - 1.0).min(a);
            let tc_a = tc_at(model, ws, path.schedule.at(a + 1e-9), &path.commanded_qa(a))? * scale;
            let tc_b = tc_at(
                model,
                ws,
                path.schedule.at(a + d),
                &path.commanded_qa(a + d),
            )? * scale;
            push_switch(&mut out, before, tc_a);
            push_switch(&mut out, a + 0.5 * d, tc_b);
        } else if out.last().is_some_and(|w| w.Tc != tc0) {
            push_switch(&mut out, a.max(prev_end), tc0);
        }
        prev_end = a + d;
    }
    Ok(out)
}

fn push_switch(out: &mut Vec<TcSwitch>, at: f64, Tc: f64) {
    match out.last_mut() {
        Some(last) if at <= last.at => {
            last.Tc = Tc;
        }
        _ => out.push(TcSwitch { at, Tc }),
    }
}
