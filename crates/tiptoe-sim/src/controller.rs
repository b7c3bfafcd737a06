//! Where a scenario's controller is built: [`build`] matches the scenario's `[controller] kind` and
//! makes the law (any [`ControlLaw`]) from its keys. This is the one place that knows the kinds; the
//! plant, the servo and the event loop drive whatever it returns.
//!
//! **Adding a controller**: its law in one file under `crates/tiptoe-core/src/controllers/`, and one
//! arm in [`build`] below (with its keys in [`crate::scenario::ControllerSpec`]).
#![allow(non_snake_case)]

use crate::scenario::{ControllerKind, GainsSpec, Scenario, ServoMode};
use tiptoe_core::command::CommandSpec;
use tiptoe_core::controllers::azad2016::{Azad2016, Azad2016Settings};
use tiptoe_core::controllers::featherstone::{
    DriftCompensation, Featherstone, FeatherstoneSettings, GainSchedule,
};
use tiptoe_core::controllers::grizzle2005::{Grizzle2005, Grizzle2005Settings};
use tiptoe_core::controllers::lqr::{Lqr, LqrSettings};
use tiptoe_core::plan::{commanded_qa as plan_qa, MotionSchedule};
use tiptoe_core::{Blend, ControlLaw, Error, FilterSettings, Plan, PlanSpec, Redefinition};

/// A law built from a scenario, with what the run reports about it.
pub struct Built {
    /// The law.
    pub law: Box<dyn ControlLaw>,
    /// The time constant of its acausal filter (s), NaN for a law without one.
    pub Tc_filter: f64,
}

/// The balance motion W at the start of a scenario: `controller.y2`, or y2 = q2.
pub fn initial_W(s: &Scenario) -> Vec<f64> {
    s.spec.controller.y2.clone().unwrap_or_else(|| {
        let mut w = vec![0.0; s.robot.dof() - 1];
        w[0] = 1.0;
        w
    })
}

/// The scenario's redefinitions of y2.
fn redefinitions(s: &Scenario) -> Vec<Redefinition> {
    s.spec
        .controller
        .redefine
        .iter()
        .map(|r| Redefinition {
            at: r.at,
            W: r.y2.clone(),
        })
        .collect()
}

/// The commanded actuated-joint configuration q2..qn at time t (q_a = G y_c).
pub fn commanded_qa(s: &Scenario, t: f64) -> Result<Vec<f64>, Error> {
    let schedule = MotionSchedule::new(&s.robot, &initial_W(s), &redefinitions(s))?;
    Ok(plan_qa(&s.commands, &schedule, t))
}

/// The control period of a scenario's servo (s): 1/rate when sampled, else the filter's `dt` or 1 ms.
fn control_period(s: &Scenario) -> f64 {
    let spec = &s.spec;
    if spec.servo.mode == ServoMode::Sampled {
        1.0 / spec.servo.rate.unwrap_or(1000.0)
    } else {
        spec.controller.filter.dt.unwrap_or(1e-3)
    }
}

/// The plan of the paper's controller: the scenario's commands, balance motions and filter.
fn plan_spec(s: &Scenario) -> PlanSpec {
    let f = &s.spec.controller.filter;
    let period = control_period(s);
    PlanSpec {
        commands: s
            .command_specs
            .iter()
            .map(|c| CommandSpec {
                initial: c.initial,
                segments: c.segments.clone(),
            })
            .collect(),
        W: initial_W(s),
        redefinitions: redefinitions(s),
        start: s.spec.time.start,
        end: s.spec.time.end,
        filter: FilterSettings {
            kind: f.kind,
            Tc: f.Tc,
            Tc_scale: f.Tc_scale,
            horizon: f.horizon,
            dt: f.dt.unwrap_or(period),
        },
    }
}

/// Build the scenario's law for a run that starts at the state `x0` (q, q̇). Errors where the design
/// fails at that state (e.g. no balance model there).
pub fn build(s: &Scenario, x0: &[f64]) -> Result<Built, Error> {
    // one arm per kind of controller
    match s.spec.controller.kind {
        ControllerKind::Featherstone2017 => featherstone_2017(s, x0),
        ControllerKind::Lqr => rival(lqr(s)?),
        ControllerKind::Azad2016 => rival(azad_2016(s)?),
        ControllerKind::Grizzle2005 => rival(grizzle_2005(s)?),
    }
}

fn rival(law: Box<dyn ControlLaw>) -> Result<Built, Error> {
    Ok(Built {
        law,
        Tc_filter: f64::NAN,
    })
}

/// The y-commands as core commands (the rivals follow y2 = q2, and the LQR q3..qn).
fn rival_commands(s: &Scenario) -> Result<Vec<tiptoe_core::command::Command>, Error> {
    s.command_specs
        .iter()
        .map(|c| {
            CommandSpec {
                initial: c.initial,
                segments: c.segments.clone(),
            }
            .build()
        })
        .collect()
}

fn lqr(s: &Scenario) -> Result<Box<dyn ControlLaw>, Error> {
    let n = s.controller_model.dof();
    let mut settings = LqrSettings::spong(n);
    if let Some(k) = &s.spec.controller.lqr {
        if let Some(q) = &k.q_weights {
            settings.q_weights = q.clone();
        }
        if let Some(r) = &k.r_weights {
            settings.r_weights = r.clone();
        }
        if let Some(p) = k.schedule_points {
            settings.schedule_points = p;
        }
    }
    Ok(Box::new(Lqr::new(
        s.controller_model.clone(),
        rival_commands(s)?,
        &settings,
    )?))
}

fn azad_2016(s: &Scenario) -> Result<Box<dyn ControlLaw>, Error> {
    let mut settings = Azad2016Settings::default();
    if let Some(p) = s
        .spec
        .controller
        .azad_2016
        .as_ref()
        .and_then(|k| k.poles.as_ref())
    {
        settings.poles = tiptoe_core::design::PoleSet::parse(p)?;
    }
    let c = rival_commands(s)?.swap_remove(0);
    Ok(Box::new(Azad2016::new(
        s.controller_model.clone(),
        c,
        &settings,
    )?))
}

fn grizzle_2005(s: &Scenario) -> Result<Box<dyn ControlLaw>, Error> {
    let mut settings = Grizzle2005Settings::default();
    if let Some(k) = &s.spec.controller.grizzle_2005 {
        if let Some(p) = k.poles {
            settings.poles = p;
        }
        if let Some(z) = k.zero_dynamics_pole {
            settings.zero_dynamics_pole = z;
        }
    }
    let c = rival_commands(s)?.swap_remove(0);
    Ok(Box::new(Grizzle2005::new(
        s.controller_model.clone(),
        c,
        &settings,
    )?))
}

/// The paper's controller, with each blended redefinition of y2 as a [`Blend`] from the law that keeps
/// the old y2 to the one that takes the new.
fn featherstone_2017(s: &Scenario, x0: &[f64]) -> Result<Built, Error> {
    let n = s.robot.dof();
    let c = &s.spec.controller;
    let model = &s.controller_model;
    let spec = plan_spec(s);
    // the scenario's checks make the poles required for this kind
    let poles = s.poles.clone().ok_or_else(|| Error::InvalidState {
        what: "controller.poles".into(),
        reason: "the paper's controller needs its four balance poles".into(),
    })?;
    let settings = |keep_y2_from: Option<f64>| FeatherstoneSettings {
        poles: poles.clone(),
        zeros: s.zeros.clone(),
        motion: s.motion,
        schedule: match c.gains {
            GainsSpec::EveryTick => GainSchedule::EveryTick,
            GainsSpec::Fixed => GainSchedule::Fixed {
                q: x0[..n].to_vec(),
            },
        },
        drift: c.imu_drift_rate.map(|rate| DriftCompensation {
            rate,
            dt: control_period(s),
        }),
        keep_y2_from,
    };
    let make = |keep: Option<f64>| -> Result<Featherstone, Error> {
        Featherstone::new(model.clone(), Plan::new(model, &spec)?, &settings(keep))
    };
    let blended: Vec<(f64, f64)> = c
        .redefine
        .iter()
        .filter(|r| r.blend > 0.0)
        .map(|r| (r.at, r.blend))
        .collect();
    // law i keeps the y2 in force before the (i+1)-th blended redefinition; the last follows them all
    let first = make(blended.first().map(|b| b.0))?;
    let Tc_filter = first.plan().Tc_filter();
    let mut law: Box<dyn ControlLaw> = Box::new(first);
    for (i, &(at, blend)) in blended.iter().enumerate() {
        let next = make(blended.get(i + 1).map(|b| b.0))?;
        law = Box::new(Blend::new(law, next, at, at + blend)?);
    }
    Ok(Built { law, Tc_filter })
}
