//! The robot model: plain, validated data (Pinocchio's `Model`). A [`Model`] that exists is valid: every
//! parent comes before its child, exactly one body stands on the ground by a revolute joint, masses and
//! inertias are non-negative, every number is finite and within the stated sane ranges
//! ([`MAX_GRAVITY`], [`MAX_MASS`], [`MAX_LENGTH`], [`MAX_INERTIA`], ...), so that H, C and the balance
//! model of any configuration stay far from overflow.
//!
//! Numbering follows the paper: joint *i* is the joint of the *i*-th body of the file (1-based); joint 1 is
//! the passive joint at the support point; joint 0 is the paper's fictitious prismatic joint along x
//! between the ground and joint 1 (§3.1, Eq 8), which tiptoe adds itself. Internally it is body 0, a
//! massless carriage, so that the (n+1)×(n+1) H of Eq 8 / Eq 41 comes straight out of the algorithms.

use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The kind of a joint. The plane is x horizontal, y up; a body's frame sits at its joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Joint {
    /// Rotation about the joint origin, counter-clockwise positive (rad).
    Revolute,
    /// Translation along the joint frame's x axis (m).
    PrismaticX,
    /// Translation along the joint frame's y axis (m).
    PrismaticY,
}

impl Joint {
    /// The name used in model files.
    pub fn name(self) -> &'static str {
        match self {
            Joint::Revolute => "revolute",
            Joint::PrismaticX => "prismatic-x",
            Joint::PrismaticY => "prismatic-y",
        }
    }

    /// Parse a model file's joint name.
    pub fn from_name(s: &str) -> Option<Joint> {
        match s {
            "revolute" => Some(Joint::Revolute),
            "prismatic-x" => Some(Joint::PrismaticX),
            "prismatic-y" => Some(Joint::PrismaticY),
            _ => None,
        }
    }
}

/// One body and the joint that connects it to its parent, as a model file describes it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BodySpec {
    /// Unique name.
    pub name: String,
    /// Name of the parent body, or `"ground"` for the one body on the support point.
    pub parent: String,
    /// The joint to the parent.
    pub joint: Joint,
    /// Joint position in the parent's frame at q = 0 (m).
    pub at: [f64; 2],
    /// Joint frame rotation relative to the parent's frame (rad).
    pub angle: f64,
    /// Mass (kg), ≥ 0.
    pub mass: f64,
    /// Centre of mass in this body's frame (m).
    pub com: [f64; 2],
    /// Rotational inertia about the CoM (kg m²), ≥ 0.
    pub inertia: f64,
    /// Optional far end of the link in this body's frame (m): drawn in animations and checked against the
    /// ground by the simulator's fall detection. Defaults to the CoM.
    pub tip: Option<[f64; 2]>,
}

impl BodySpec {
    /// A revolute link of the given mass, CoM and inertia, attached at `at` of `parent`.
    pub fn revolute(
        name: &str,
        parent: &str,
        at: [f64; 2],
        mass: f64,
        com: [f64; 2],
        inertia: f64,
    ) -> BodySpec {
        BodySpec {
            name: name.to_string(),
            parent: parent.to_string(),
            joint: Joint::Revolute,
            at,
            angle: 0.0,
            mass,
            com,
            inertia,
            tip: None,
        }
    }
}

/// Largest gravity accepted, m/s² (100 g: beyond any place a robot balances, and far enough from
/// overflow that H, C and the balance model stay finite).
pub const MAX_GRAVITY: f64 = 1e3;
/// Smallest gravity accepted, m/s² (a small asteroid's; with none, nothing topples).
pub const MIN_GRAVITY: f64 = 1e-3;
/// Largest mass of one body, kg.
pub const MAX_MASS: f64 = 1e6;
/// Smallest non-zero mass of one body, kg (1 µg; a massless body is written as 0). Smaller masses
/// only bring the balance model's gains (which divide by the mass) close to overflow.
pub const MIN_MASS: f64 = 1e-9;
/// Largest coordinate of a position in a model (`at`, `com`, `tip`), m.
pub const MAX_LENGTH: f64 = 1e3;
/// Largest inertia of one body about its CoM, kg m² (the largest mass at the largest length).
pub const MAX_INERTIA: f64 = MAX_MASS * MAX_LENGTH * MAX_LENGTH;
/// Largest joint frame angle, rad (a thousand radians: anything beyond is a unit mistake).
pub const MAX_ANGLE: f64 = 1e3;

/// The name of the fixed base in model files.
pub const GROUND: &str = "ground";

/// A validated planar robot model. Index `i` of every per-body array is joint/body `i`; index 0 is the
/// fictitious carriage of joint 0 (massless, prismatic along the ground's x axis, never moves).
#[derive(Clone, Debug, Serialize)]
pub struct Model {
    /// The robot's name.
    pub name: String,
    /// Magnitude of gravity (m/s²), acting along -y.
    pub gravity: f64,
    /// `parent[i] < i` for i ≥ 1; `parent[0]` is unused (the ground).
    pub parent: Vec<usize>,
    /// Joint kinds; `joint[0]` is `PrismaticX`.
    pub joint: Vec<Joint>,
    /// Joint positions in the parent frame at q = 0 (m).
    pub at: Vec<[f64; 2]>,
    /// Cosine and sine of each joint frame's fixed rotation relative to its parent.
    pub(crate) angle_cs: Vec<(f64, f64)>,
    /// Joint frame rotations (rad).
    pub angle: Vec<f64>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// CoM positions in the body frames (m).
    pub com: Vec<[f64; 2]>,
    /// Inertias about the CoM (kg m²).
    pub inertia: Vec<f64>,
    /// Far ends of the links in the body frames (m).
    pub tip: Vec<[f64; 2]>,
    /// Body names; `names[0]` is `"joint 0 (fictitious)"`.
    pub names: Vec<String>,
    /// Where the model came from (its file, or a generator), for error messages.
    pub source: String,
    chain: bool,
}

impl Model {
    /// Validate a list of bodies in file order. `source` names the file (or other origin) in errors.
    pub fn new(name: &str, gravity: f64, bodies: &[BodySpec], source: &str) -> Result<Model> {
        let model_err = |reason: String| Error::InvalidModel {
            source_name: source.to_string(),
            reason,
        };
        if !(gravity.is_finite() && gravity > 0.0) {
            return Err(model_err(format!(
                "`gravity` must be a positive number of m/s² (balancing needs gravity), got {gravity}"
            )));
        }
        if !(MIN_GRAVITY..=MAX_GRAVITY).contains(&gravity) {
            return Err(model_err(format!(
                "`gravity` = {gravity:e} m/s² is outside the range {MIN_GRAVITY}..{MAX_GRAVITY} m/s² \
                 that tiptoe accepts (Earth's is 9.81)"
            )));
        }
        if bodies.is_empty() {
            return Err(model_err(
                "the model has no bodies; add a [[body]] with parent = \"ground\"".into(),
            ));
        }
        let n = bodies.len();
        let mut m = Model {
            name: name.to_string(),
            gravity,
            parent: vec![0; n + 1],
            joint: vec![Joint::PrismaticX; n + 1],
            at: vec![[0.0; 2]; n + 1],
            angle_cs: vec![(1.0, 0.0); n + 1],
            angle: vec![0.0; n + 1],
            mass: vec![0.0; n + 1],
            com: vec![[0.0; 2]; n + 1],
            inertia: vec![0.0; n + 1],
            tip: vec![[0.0; 2]; n + 1],
            names: Vec::with_capacity(n + 1),
            source: source.to_string(),
            chain: false,
        };
        m.names.push("joint 0 (fictitious)".to_string());
        let mut on_ground: Option<usize> = None;
        for (k, b) in bodies.iter().enumerate() {
            let i = k + 1;
            let bad = |field: &str, reason: String| Error::InvalidBody {
                source_name: source.to_string(),
                index: i,
                body: b.name.clone(),
                field: field.to_string(),
                reason,
            };
            if b.name.is_empty() {
                return Err(bad("name", "must not be empty".into()));
            }
            if b.name == GROUND {
                return Err(bad(
                    "name",
                    "\"ground\" is reserved for the fixed base".into(),
                ));
            }
            if m.names[1..].iter().any(|x| x == &b.name) {
                return Err(bad("name", "another body already has this name".into()));
            }
            let parent = if b.parent == GROUND {
                if let Some(first) = on_ground {
                    return Err(bad(
                        "parent",
                        format!(
                            "a second body on the ground (body {first} {:?} is already on it); a balancing robot has one point of support",
                            bodies[first - 1].name
                        ),
                    ));
                }
                if b.joint != Joint::Revolute {
                    return Err(bad(
                        "joint",
                        format!("the body on the ground must have a revolute joint (the passive joint 1), got \"{}\"", b.joint.name()),
                    ));
                }
                on_ground = Some(i);
                0
            } else if let Some(p) = m.names[1..].iter().position(|x| x == &b.parent) {
                p + 1
            } else if let Some(p) = bodies.iter().position(|x| x.name == b.parent) {
                return Err(bad(
                    "parent",
                    format!("parent {:?} comes after this body (it is body {}); list parents before their children", b.parent, p + 1),
                ));
            } else {
                return Err(bad(
                    "parent",
                    format!(
                        "unknown parent {:?} (not \"ground\" nor a body named earlier)",
                        b.parent
                    ),
                ));
            };
            for (field, v) in [
                ("at", b.at[0]),
                ("at", b.at[1]),
                ("angle", b.angle),
                ("mass", b.mass),
                ("com", b.com[0]),
                ("com", b.com[1]),
                ("inertia", b.inertia),
            ] {
                if !v.is_finite() {
                    return Err(bad(field, format!("must be a finite number, got {v}")));
                }
            }
            if let Some(t) = b.tip {
                if !(t[0].is_finite() && t[1].is_finite()) {
                    return Err(bad("tip", "must be finite".into()));
                }
            }
            if b.mass < 0.0 {
                return Err(bad("mass", format!("must be ≥ 0 kg, got {}", b.mass)));
            }
            if b.mass > MAX_MASS || (b.mass > 0.0 && b.mass < MIN_MASS) {
                return Err(bad(
                    "mass",
                    format!(
                        "{:e} kg is outside the range {MIN_MASS:e}..{MAX_MASS:e} kg that tiptoe \
                         accepts (0 for a massless body)",
                        b.mass
                    ),
                ));
            }
            for (field, v) in [
                ("at", b.at[0]),
                ("at", b.at[1]),
                ("com", b.com[0]),
                ("com", b.com[1]),
            ]
            .into_iter()
            .chain(
                b.tip
                    .into_iter()
                    .flat_map(|t| [("tip", t[0]), ("tip", t[1])]),
            ) {
                if v.abs() > MAX_LENGTH {
                    return Err(bad(
                        field,
                        format!("{v:e} m is beyond ±{MAX_LENGTH} m, the lengths tiptoe accepts"),
                    ));
                }
            }
            if b.angle.abs() > MAX_ANGLE {
                return Err(bad(
                    "angle",
                    format!("{:e} rad is beyond ±{MAX_ANGLE} rad", b.angle),
                ));
            }
            if b.inertia > MAX_INERTIA {
                return Err(bad(
                    "inertia",
                    format!(
                        "{:e} kg m² is beyond {MAX_INERTIA:e} kg m², the inertias tiptoe accepts",
                        b.inertia
                    ),
                ));
            }
            if b.inertia < 0.0 {
                return Err(bad(
                    "inertia",
                    format!(
                        "must be ≥ 0 kg m² (inertia about the CoM), got {}",
                        b.inertia
                    ),
                ));
            }
            m.parent[i] = parent;
            m.joint[i] = b.joint;
            m.at[i] = b.at;
            m.angle[i] = b.angle;
            m.angle_cs[i] = (b.angle.cos(), b.angle.sin());
            m.mass[i] = b.mass;
            m.com[i] = b.com;
            m.inertia[i] = b.inertia;
            m.tip[i] = b.tip.unwrap_or(b.com);
            m.names.push(b.name.clone());
        }
        if on_ground != Some(1) {
            return Err(model_err(match on_ground {
                None => "no body stands on the ground: the first body needs parent = \"ground\""
                    .to_string(),
                Some(_) => "the body on the ground must be the first body in the file".to_string(),
            }));
        }
        m.chain = (1..=n).all(|i| m.parent[i] == i - 1);
        if m.total_mass() <= 0.0 {
            return Err(model_err("the total mass is zero".into()));
        }
        Ok(m)
    }

    /// Number of real joints n (q1..qn); H is (n+1)×(n+1) with joint 0.
    #[inline]
    pub fn dof(&self) -> usize {
        self.parent.len() - 1
    }

    /// Whether `other` has the same dynamics: the same tree, joints, joint frames, gravity and mass
    /// properties, compared exactly (names, tips and the source may differ). Two such models give
    /// bit-identical H and C at every state, so one computation can serve both (a simulator whose
    /// controller's model is the robot's: [`crate::ControlLaw::output_on`]).
    pub fn same_dynamics(&self, other: &Model) -> bool {
        self.gravity == other.gravity
            && self.parent == other.parent
            && self.joint == other.joint
            && self.at == other.at
            && self.angle == other.angle
            && self.angle_cs == other.angle_cs
            && self.mass == other.mass
            && self.com == other.com
            && self.inertia == other.inertia
    }

    /// Whether the tree is an unbranched chain (parent of i is i - 1), which the CRBA exploits.
    #[inline]
    pub fn is_chain(&self) -> bool {
        self.chain
    }

    /// Total mass m (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// The bodies back as specs (file order), e.g. to write a model file or perturb a model.
    pub fn body_specs(&self) -> Vec<BodySpec> {
        (1..=self.dof())
            .map(|i| BodySpec {
                name: self.names[i].clone(),
                parent: if self.parent[i] == 0 {
                    GROUND.to_string()
                } else {
                    self.names[self.parent[i]].clone()
                },
                joint: self.joint[i],
                at: self.at[i],
                angle: self.angle[i],
                mass: self.mass[i],
                com: self.com[i],
                inertia: self.inertia[i],
                tip: Some(self.tip[i]),
            })
            .collect()
    }

    /// Check a joint-space vector of q1..qn (length n, finite).
    pub fn check_vector(&self, what: &str, v: &[f64]) -> Result<()> {
        if v.len() != self.dof() {
            return Err(Error::InvalidState {
                what: what.to_string(),
                reason: format!(
                    "has {} entries, the model {:?} has {} joints",
                    v.len(),
                    self.name,
                    self.dof()
                ),
            });
        }
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidState {
                what: what.to_string(),
                reason: format!("entry {} (joint {}) is {}", k, k + 1, v[k]),
            });
        }
        Ok(())
    }

    /// An n-link planar chain of revolute joints pointing up at q = 0: links of length `length` and mass
    /// `mass`, uniform rods (CoM at mid-length, inertia m l²/12). For tests and benchmarks.
    pub fn chain(n: usize, length: f64, mass: f64) -> Result<Model> {
        let bodies: Vec<BodySpec> = (1..=n)
            .map(|i| {
                let parent = if i == 1 {
                    GROUND.to_string()
                } else {
                    format!("link{}", i - 1)
                };
                let mut b = BodySpec::revolute(
                    &format!("link{i}"),
                    &parent,
                    [0.0, if i == 1 { 0.0 } else { length }],
                    mass,
                    [0.0, length / 2.0],
                    mass * length * length / 12.0,
                );
                b.tip = Some([0.0, length]);
                b
            })
            .collect();
        Model::new(
            &format!("{n}-link chain"),
            9.81,
            &bodies,
            "<chain generator>",
        )
    }

    /// A random kinematic tree of n bodies, reproducible from `seed` (ChaCha8): each body's parent is a
    /// uniformly chosen earlier body, about one joint in five (never joint 1) is prismatic, positions,
    /// masses (0.1–2 kg), CoMs and inertias (0–0.1 kg m²) are random. For property tests.
    pub fn random_tree(n: usize, seed: u64) -> Result<Model> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut bodies = Vec::with_capacity(n);
        for i in 1..=n {
            let parent = if i == 1 {
                GROUND.to_string()
            } else {
                format!("b{}", rng.random_range(1..i))
            };
            let joint = if i == 1 {
                Joint::Revolute
            } else {
                match rng.random_range(0..10) {
                    0 => Joint::PrismaticX,
                    1 => Joint::PrismaticY,
                    _ => Joint::Revolute,
                }
            };
            let mut u = |a: f64, b: f64| rng.random_range(a..b);
            bodies.push(BodySpec {
                name: format!("b{i}"),
                parent,
                joint,
                at: if i == 1 {
                    [0.0, 0.0]
                } else {
                    [u(-0.5, 0.5), u(-0.5, 0.5)]
                },
                angle: u(-1.0, 1.0),
                mass: u(0.1, 2.0),
                com: [u(-0.4, 0.4), u(-0.4, 0.4)],
                inertia: u(0.0, 0.1),
                tip: None,
            });
        }
        Model::new(
            &format!("random tree {n} (seed {seed})"),
            9.81,
            &bodies,
            "<random tree generator>",
        )
    }
}

/// Subtree sums over the tree of `parent` (book §4.1: the backward pass of the RNEA and the CRBA):
/// `x_λ(i) += x_i` for i = nb-1 down to 1, so that each `x_i` becomes the sum over the subtree of i.
///
/// A body's subtree sum is handed to its parent in a register when the parent is the body before it (all
/// of a chain, most of a tree), and through memory otherwise; the additions are the same and in the same
/// order as the plain loop's, so the sums are bit for bit the same. (Through memory, each addition would
/// wait for the store of the previous one: measured, the register hand-over makes a 64-link chain's
/// backward passes about twice as fast.)
#[inline(always)]
pub(crate) fn subtree_sums<T: Copy + std::ops::Add<Output = T>>(parent: &[usize], x: &mut [T]) {
    let nb = x.len();
    let parent = &parent[..nb];
    let mut carry: Option<T> = None; // the subtree sum of body i+1, if its parent is i
    for i in (1..nb).rev() {
        let xi = match carry {
            Some(c) => x[i] + c,
            None => x[i],
        };
        x[i] = xi;
        let p = parent[i];
        if p + 1 == i {
            carry = Some(xi);
        } else {
            x[p] = x[p] + xi;
            carry = None;
        }
    }
    if let Some(c) = carry {
        x[0] = x[0] + c;
    }
}
