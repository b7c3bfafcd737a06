//! The one rule on sizes for the whole API, and the checks that carry it out.
//!
//! Every joint-space slice is q1..qn (length n = [`Model::dof`]); a [`Workspace`] must come from
//! [`Workspace::new`] of the same model (or of one with the same tree), a [`BalanceMotion`] from
//! [`BalanceMotion::new`] for it, a [`Balance`] from [`Balance::new`] with the motion's `n3()`.
//! The sizes are checked on entry, always (also in release builds: a few integer comparisons):
//!
//! * a function that returns a `Result` (`forward_dynamics`, `Balance::at`, `Balance::update`,
//!   `balanced_q1`, `BalanceMotion::new`, the controller's tick) returns [`Error::Size`], which names
//!   the function, the argument and both lengths;
//! * an allocation-free kernel that returns no `Result` (`crba`, `rnea`, `h_and_c`,
//!   `position_kinematics`, `velocity_kinematics`, `BalanceMotion::y_from_qa` / `qa_from_y`)
//!   **panics** with that same message; its checked twin in this module (`try_crba`, `try_rnea`,
//!   `try_h_and_c`) returns the error instead.
//!
//! A longer slice is as wrong as a shorter one: nothing is silently ignored.

use crate::balance::{Balance, BalanceMotion};
use crate::model::Model;
use crate::workspace::Workspace;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

fn joints(model: &Model) -> String {
    format!("the model {:?} has {} joints", model.name, model.dof())
}

// Each check is an inlined comparison in front of a cold function that builds the error (and checks
// again): on the hot path of a control tick or an integrator stage a check costs a few instructions.

/// `found == n` for a slice of q1..qn of `model`.
#[inline]
pub(crate) fn joint_slice(
    function: &'static str,
    argument: &'static str,
    model: &Model,
    found: usize,
) -> Result<()> {
    if found == model.dof() {
        Ok(())
    } else {
        joint_slice_error(function, argument, model, found)
    }
}

#[cold]
#[inline(never)]
fn joint_slice_error(
    function: &'static str,
    argument: &'static str,
    model: &Model,
    found: usize,
) -> Result<()> {
    if found == model.dof() {
        Ok(())
    } else {
        Err(Error::Size {
            function,
            argument,
            expected: model.dof(),
            found,
            why: joints(model),
        })
    }
}

/// The workspace was made for `model` (or a model with the same tree).
#[inline]
pub(crate) fn workspace(function: &'static str, model: &Model, ws: &Workspace) -> Result<()> {
    if ws.H.nrows() == model.parent.len()
        && ((ws.chain && model.is_chain()) || ws.parent[..] == model.parent[..])
    {
        Ok(())
    } else {
        workspace_error(function, model, ws)
    }
}

#[cold]
#[inline(never)]
fn workspace_error(function: &'static str, model: &Model, ws: &Workspace) -> Result<()> {
    let nb = model.dof() + 1;
    let found = ws.H.nrows();
    if found != nb || ws.parent.len() != nb {
        return Err(Error::Size {
            function,
            argument: "ws (rows of ws.H)",
            expected: nb,
            found,
            why: format!(
                "{} plus joint 0: the workspace was made for another model",
                joints(model)
            ),
        });
    }
    if ws.parent[..] != model.parent[..] {
        return Err(Error::Size {
            function,
            argument: "ws (its model's tree)",
            expected: nb,
            found,
            why: format!(
                "the workspace was made for a model of {} bodies with another tree (parents {:?}, \
                 this model's {:?})",
                nb - 1,
                &ws.parent[1..],
                &model.parent[1..]
            ),
        });
    }
    Ok(())
}

/// The balance motion was made for `model`.
#[inline]
pub(crate) fn motion(function: &'static str, model: &Model, m: &BalanceMotion) -> Result<()> {
    let consistent = m.pivot < m.W.len() && m.y3_joints.len() + 1 == m.W.len();
    if m.W.len() == model.dof().saturating_sub(1) && consistent {
        Ok(())
    } else {
        motion_error(function, model, m)
    }
}

#[cold]
#[inline(never)]
fn motion_error(function: &'static str, model: &Model, m: &BalanceMotion) -> Result<()> {
    let expected = model.dof().saturating_sub(1);
    let consistent = m.pivot < m.W.len() && m.y3_joints.len() + 1 == m.W.len();
    if m.W.len() != expected || !consistent {
        return Err(Error::Size {
            function,
            argument: "motion (weights W)",
            expected,
            found: m.W.len(),
            why: format!(
                "{}, so W has n - 1 weights over q2..qn: the balance motion was made for another model",
                joints(model)
            ),
        });
    }
    Ok(())
}

/// The balance result has room for the motion's y3 coordinates.
#[inline]
pub(crate) fn balance(function: &'static str, m: &BalanceMotion, b: &Balance) -> Result<()> {
    let n3 = m.n3();
    if b.H03.len() == n3 && b.H13.len() == n3 && b.E.len() == n3 && b.Y3.len() == n3 {
        Ok(())
    } else {
        balance_error(function, m, b)
    }
}

#[cold]
#[inline(never)]
fn balance_error(function: &'static str, m: &BalanceMotion, b: &Balance) -> Result<()> {
    let n3 = m.n3();
    for (argument, found) in [
        ("self.H03", b.H03.len()),
        ("self.H13", b.H13.len()),
        ("self.E", b.E.len()),
        ("self.Y3", b.Y3.len()),
    ] {
        if found != n3 {
            return Err(Error::Size {
                function,
                argument,
                expected: n3,
                found,
                why: "the motion has this many y3 coordinates: make the Balance with Balance::new(motion.n3())".into(),
            });
        }
    }
    Ok(())
}

/// Panics with the error's message: the rule for kernels that return no `Result`.
#[track_caller]
#[inline]
pub(crate) fn or_panic(r: Result<()>) {
    if let Err(e) = r {
        panic!("{e}");
    }
}

/// [`crate::crba()`], checked: an [`Error::Size`] instead of a panic for a wrong `q` or workspace.
pub fn try_crba<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64]) -> Result<&'w DMatrix<f64>> {
    workspace("crba", model, ws)?;
    joint_slice("crba", "q", model, q.len())?;
    Ok(crate::crba(model, ws, q))
}

/// [`crate::rnea()`], checked: an [`Error::Size`] instead of a panic for a wrong slice or workspace.
pub fn try_rnea<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<&'w DVector<f64>> {
    workspace("rnea", model, ws)?;
    joint_slice("rnea", "q", model, q.len())?;
    joint_slice("rnea", "qd", model, qd.len())?;
    joint_slice("rnea", "qdd", model, qdd.len())?;
    Ok(crate::rnea(model, ws, q, qd, qdd))
}

/// [`crate::h_and_c`], checked: an [`Error::Size`] instead of a panic for a wrong slice or workspace.
pub fn try_h_and_c(model: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    workspace("h_and_c", model, ws)?;
    joint_slice("h_and_c", "q", model, q.len())?;
    joint_slice("h_and_c", "qd", model, qd.len())?;
    crate::h_and_c(model, ws, q, qd);
    Ok(())
}
