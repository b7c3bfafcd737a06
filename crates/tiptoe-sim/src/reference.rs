//! The reference a controller receives: the filtered balance command y2f with its derivatives, the y3
//! commands and the filtered ẏ3c (Eq 48), from the scenario's commands and filter choice.
//!
//! The filter is linear and time-invariant for constant Tc, so the filtered ẏ3c is the derivative of the
//! filtered y3c: one filter per coordinate serves both.
#![allow(non_snake_case)]

use crate::scenario::{FilterKind, Scenario};
use std::cell::RefCell;
use tiptoe_core::command::Segment;
use tiptoe_core::command::{Command, Derivs};
use tiptoe_core::filter::{ExactFilter, GridSettings, StitchedFilter, TcSwitch, VaryingTcFilter};
use tiptoe_core::preview::{PreviewFilter, PreviewSettings, VaryingPreviewFilter};
use tiptoe_core::{balanced_q1, Balance, BalanceMotion, Error, Model, Workspace};

type TcFn = Box<dyn Fn(f64) -> f64>;

enum Channel {
    Exact(ExactFilter),
    Stitched(StitchedFilter),
    Varying(Box<VaryingTcFilter<TcFn>>),
    Online(Box<PreviewFilter>),
    OnlineVarying(Box<VaryingPreviewFilter>),
    Raw,
}

/// Filters for every coordinate (index 0 = y2).
pub struct References {
    commands: Vec<Command>,
    /// Tc of the commanded configuration at a time (for the online varying filter).
    tc_source: Option<TcFn>,
    channels: Vec<Channel>,
    /// The filter's (constant) time constant, or the value at the start for a varying one (s).
    pub Tc_filter: f64,
    horizon: f64,
}

/// The balance model's Tc at a configuration (q1 is chosen to balance the robot), with W.
pub fn tc_at(model: &Model, ws: &mut Workspace, W: &[f64], qa: &[f64]) -> Result<f64, Error> {
    let n = model.dof();
    let mut q = vec![0.0; n];
    q[1..].copy_from_slice(qa);
    q[0] = balanced_q1(model, ws, &q)?;
    let b = Balance::at(model, ws, &BalanceMotion::new(model, W)?, &q, &vec![0.0; n])?;
    Ok(b.Tc)
}

/// The balance motion W in force at time t.
pub fn W_at(s: &Scenario, t: f64) -> Vec<f64> {
    let mut w = s.spec.controller.y2.clone().unwrap_or_else(|| {
        let mut w = vec![0.0; s.robot.dof() - 1];
        w[0] = 1.0;
        w
    });
    for r in &s.spec.controller.redefine {
        if t >= r.at {
            w = r.y2.clone();
        }
    }
    w
}

/// Tc of the controller's model at the configuration commanded for time t, balanced (q1 chosen so).
pub fn tc_along(model: &Model, ws: &mut Workspace, s: &Scenario, t: f64) -> Result<f64, Error> {
    tc_at(model, ws, &W_at(s, t), &commanded_qa(s, t)?)
}

/// The commanded actuated-joint configuration q2..qn at time t (q_a = G y_c).
pub fn commanded_qa(s: &Scenario, t: f64) -> Result<Vec<f64>, Error> {
    let motion = BalanceMotion::new(&s.robot, &W_at(s, t))?;
    let y: Vec<f64> = s.commands.iter().map(|c| c.value(t)).collect();
    let mut qa = vec![0.0; y.len()];
    motion.qa_from_y(&y, &mut qa);
    Ok(qa)
}

impl References {
    /// Build the filters of a scenario. `dt` is the control period for the online filter.
    pub fn new(s: &Scenario, dt: f64) -> Result<References, Error> {
        let f = &s.spec.controller.filter;
        let model = &s.controller_model;
        let mut ws = Workspace::new(model);
        let t0 = s.spec.time.start;
        let tc0 = match f.Tc {
            Some(tc) => tc,
            None => tc_along(model, &mut ws, s, t0)?,
        } * f.Tc_scale;
        let horizon = f.horizon.unwrap_or(4.0 * tc0);
        // the Tc of the commanded path, once for every coordinate: evaluated at each previewed sample
        // (online-varying), or tabulated every 2 ms over the run and its preview (varying)
        let tc_source: Option<TcFn> = if f.kind == FilterKind::OnlineVarying {
            let (sc, m) = (s.clone(), model.clone());
            let ws = RefCell::new(Workspace::new(model));
            let scale = f.Tc_scale;
            Some(Box::new(move |t: f64| {
                tc_along(&m, &mut ws.borrow_mut(), &sc, t).map_or(f64::NAN, |x| x * scale)
            }))
        } else {
            None
        };
        let (ta, tb, step) = (t0, s.spec.time.end + horizon, 2e-3);
        let tc_table: std::rc::Rc<Vec<f64>> = if f.kind == FilterKind::Varying {
            let m = ((tb - ta) / step).ceil() as usize + 1;
            let mut table = Vec::with_capacity(m);
            for k in 0..m {
                table.push(tc_along(model, &mut ws, s, ta + k as f64 * step)? * f.Tc_scale);
            }
            std::rc::Rc::new(table)
        } else {
            Default::default()
        };
        let mut channels = Vec::new();
        for (k, c) in s.commands.iter().enumerate() {
            channels.push(match f.kind {
                FilterKind::Exact => Channel::Exact(ExactFilter::new(c, tc0)?),
                FilterKind::None => Channel::Raw,
                FilterKind::Stitched => {
                    let switches = ramp_switches(s, k, tc0, f.Tc_scale, model, &mut ws)?;
                    Channel::Stitched(StitchedFilter::new(c, tc0, &switches)?)
                }
                FilterKind::Online => {
                    let mut p = PreviewFilter::new(PreviewSettings {
                        dt,
                        Tc: tc0,
                        horizon: Some(horizon),
                    })?;
                    p.prefill(t0, |t| c.value(t));
                    Channel::Online(Box::new(p))
                }
                FilterKind::OnlineVarying => {
                    let mut p = VaryingPreviewFilter::new(dt, horizon)?;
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
        Ok(References {
            commands: s.commands.clone(),
            tc_source,
            channels,
            Tc_filter: tc0,
            horizon,
        })
    }

    /// The command of coordinate k at t.
    pub fn command(&self, k: usize, t: f64) -> Derivs {
        self.commands[k].eval(t)
    }

    /// The filtered signal of coordinate k at t (the command itself without a filter). For the online
    /// filter, the value at its current tick (t is ignored).
    pub fn filtered(&self, k: usize, t: f64) -> Derivs {
        match &self.channels[k] {
            Channel::Exact(f) => f.eval(t),
            Channel::Stitched(f) => f.eval(t),
            Channel::Varying(f) => f.eval(t),
            Channel::Online(p) => p.output(),
            Channel::OnlineVarying(p) => p.output(),
            Channel::Raw => self.commands[k].eval(t),
        }
    }

    /// Advance the online filters by one tick (no-op for the others).
    pub fn tick(&mut self) {
        let mut tc_far = None;
        for (c, ch) in self.commands.iter().zip(self.channels.iter_mut()) {
            match ch {
                Channel::Online(p) => {
                    let t = p.next_sample_time();
                    p.tick(c.value(t));
                }
                Channel::OnlineVarying(p) => {
                    let t = p.next_sample_time();
                    // one Tc per tick serves every coordinate; a Tc that does not exist there (c_y ≤ 0)
                    // keeps the previous one
                    let tc = *tc_far
                        .get_or_insert_with(|| self.tc_source.as_ref().map_or(f64::NAN, |f| f(t)));
                    let _ = p.tick(c.value(t), tc);
                }
                _ => {}
            }
        }
    }

    /// The preview horizon (s).
    pub fn horizon(&self) -> f64 {
        self.horizon
    }
}

/// The Tc switches of the paper's §6.1 stitching for coordinate k: before each ramp (from the end of the
/// previous segment) the Tc of the ramp's start configuration, from its midpoint the Tc of its end
/// configuration, and the constant `tc0` again from the next non-ramp segment on. Where exactly the paper
/// stitched is not stated; these switch times are our choice.
fn ramp_switches(
    s: &Scenario,
    k: usize,
    tc0: f64,
    scale: f64,
    model: &Model,
    ws: &mut Workspace,
) -> Result<Vec<TcSwitch>, Error> {
    let segs = &s.command_specs[k].segments;
    let mut out: Vec<TcSwitch> = Vec::new();
    let mut prev_end = s.spec.time.start;
    for seg in segs {
        let (a, d) = (seg.at(), seg.duration());
        let is_ramp = matches!(seg, Segment::Ramp { .. } | Segment::RampTo { .. }) && d > 0.0;
        if is_ramp {
            let before = prev_end.max(a - 1.0).min(a);
            let tc_a = tc_at(model, ws, &W_at(s, a + 1e-9), &commanded_qa(s, a)?)? * scale;
            let tc_b = tc_at(model, ws, &W_at(s, a + d), &commanded_qa(s, a + d)?)? * scale;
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
