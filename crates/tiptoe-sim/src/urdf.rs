//! Import a URDF robot as a tiptoe model (`tiptoe import robot.urdf`), read with the `urdf-rs` crate.
//!
//! A URDF describes a robot in 3D; tiptoe's robots move in a plane. The import:
//!
//! 1. finds the plane the joints turn in: every revolute or continuous joint's axis (in world
//!    coordinates at q = 0) must lie along the same coordinate axis, whose normal plane it is (`xz` for
//!    axes along y, `xy` for z, `yz` for x), or takes it from `--plane` and checks every axis against it;
//! 2. maps the plane's first axis to tiptoe's x and its second to tiptoe's y (up, gravity along -y):
//!    `xz` → (x, z), `xy` → (x, y), `yz` → (y, z); tiptoe's positive (counter-clockwise) sense is about
//!    the normal `n = first × second` (-y for `xz`), so a joint whose axis is `-n` turns the other way
//!    and its tiptoe coordinate is minus the URDF's (said in the notes);
//! 3. takes the root link as the ground (its mass is ignored), the one moving joint from it as the
//!    passive support joint 1, and each further revolute/continuous/prismatic joint as a body whose
//!    frame is the joint's frame (tiptoe's convention); links fixed to a body are merged into it (mass,
//!    CoM and the inertia about n by the parallel-axis theorem);
//! 4. projects each link's CoM and inertia onto the plane: the inertia about n is `nᵀ R I Rᵀ n`.
//!
//! It refuses, naming the joint or link, what is not planar (an axis not normal to the plane, a
//! floating or ball joint, a link frame tilted out of the plane, a mass off the plane) or not supported
//! (a `planar` joint, a mimic joint, a prismatic support joint or a prismatic axis oblique in its frame,
//! more than one moving joint on the ground, more than one root). What it keeps of the limits: the
//! effort limit of each actuated joint, as a ready `[[actuator]]` entry for a scenario (tiptoe's model
//! file has no torque limits: the scenario's actuator model holds them); position and velocity limits,
//! damping and friction have no place in the model and are listed as ignored.
#![allow(non_snake_case)]

use std::collections::HashMap;
use std::fmt;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Vector3};
use tiptoe_core::{BodySpec, Joint, Model};

/// The plane of a planar robot in URDF coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// Joints turn about y; tiptoe's (x, y) = URDF (x, z).
    XZ,
    /// Joints turn about z; tiptoe's (x, y) = URDF (x, y).
    XY,
    /// Joints turn about x; tiptoe's (x, y) = URDF (y, z).
    YZ,
}

impl Plane {
    /// `xz`, `xy` or `yz`.
    pub fn parse(s: &str) -> Option<Plane> {
        match s.trim().to_ascii_lowercase().as_str() {
            "xz" => Some(Plane::XZ),
            "xy" => Some(Plane::XY),
            "yz" => Some(Plane::YZ),
            _ => None,
        }
    }

    /// The URDF directions of tiptoe's x and y axes.
    fn basis(self) -> (Vector3<f64>, Vector3<f64>) {
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        match self {
            Plane::XZ => (x, z),
            Plane::XY => (x, y),
            Plane::YZ => (y, z),
        }
    }

    /// The normal about which tiptoe's angles are counter-clockwise: `first × second`.
    pub fn normal(self) -> Vector3<f64> {
        let (a, b) = self.basis();
        a.cross(&b)
    }
}

impl fmt::Display for Plane {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Plane::XZ => "xz",
            Plane::XY => "xy",
            Plane::YZ => "yz",
        })
    }
}

/// Why a URDF could not be imported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read or is not valid URDF.
    #[error("{file}: {reason}")]
    Read {
        /// The file.
        file: String,
        /// What the reader said.
        reason: String,
    },
    /// Something that does not move in one plane.
    #[error("{file}: {what} {name:?} is not planar: {reason}")]
    NotPlanar {
        /// The file.
        file: String,
        /// `joint` or `link`.
        what: &'static str,
        /// The joint's or link's name.
        name: String,
        /// Why.
        reason: String,
    },
    /// Something planar that tiptoe's model cannot describe.
    #[error("{file}: {what} {name:?} is not supported: {reason}")]
    Unsupported {
        /// The file.
        file: String,
        /// `joint`, `link` or `robot`.
        what: &'static str,
        /// The joint's or link's name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The bodies made a model that tiptoe's checks refuse (e.g. a massless body).
    #[error("{0}")]
    Model(String),
}

/// A URDF robot as a tiptoe model.
#[derive(Debug, Clone)]
pub struct UrdfImport {
    /// The model.
    pub model: Model,
    /// The plane found or given.
    pub plane: Plane,
    /// What was kept, converted or ignored, one sentence each.
    pub notes: Vec<String>,
    /// Effort limits of the actuated joints: (tiptoe joint number 2..n, N·m or N).
    pub effort_limits: Vec<(usize, f64)>,
}

impl UrdfImport {
    /// The model file text: a header saying where it came from, the notes and the effort limits as a
    /// scenario's `[[actuator]]` entries (commented), then the model.
    pub fn to_toml(&self, source: &str) -> String {
        let mut s = format!(
            "# Imported by `tiptoe import` from {source} (plane {}: tiptoe's x, y are the URDF's {}).\n",
            self.plane,
            match self.plane {
                Plane::XZ => "x, z",
                Plane::XY => "x, y",
                Plane::YZ => "y, z",
            }
        );
        for n in &self.notes {
            s += &format!("# - {n}\n");
        }
        if !self.effort_limits.is_empty() {
            s += "# The URDF's effort limits, as a scenario's actuator model (paste into a scenario):\n";
            for (j, e) in &self.effort_limits {
                s += &format!("#   [[actuator]]\n#   joint = {j}\n#   max_torque = {e}\n");
            }
        }
        s += "\n";
        s + &self.model.to_toml_string()
    }
}

/// Tolerance for "along an axis" and "in the plane" on unit vectors and lengths in m: URDF files
/// print 4-6 digits, so 1e-6.
const TOL: f64 = 1e-6;

/// A link frame at q = 0 in URDF world coordinates.
#[derive(Clone, Copy)]
struct Frame {
    p: Vector3<f64>,
    R: Matrix3<f64>,
}

fn rpy(r: &[f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix()
}

/// One body in the making: its frame (the joint's), and its links' mass points.
struct Part {
    mass: f64,
    com: Vector3<f64>,
    /// inertia about n through this part's own CoM
    In: f64,
}

/// Import a URDF file; `plane` None finds it from the joint axes.
pub fn import_file(path: impl AsRef<Path>, plane: Option<Plane>) -> Result<UrdfImport, UrdfError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let text = crate::bundled::read_to_string(path).map_err(|e| UrdfError::Read {
        file: file.clone(),
        reason: format!("cannot read the file: {e}"),
    })?;
    import_str(&text, &file, plane)
}

/// Import URDF text; `file` names it in messages.
pub fn import_str(text: &str, file: &str, plane: Option<Plane>) -> Result<UrdfImport, UrdfError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Read {
        file: file.into(),
        reason: format!("not valid URDF: {e}"),
    })?;
    let not_planar = |what: &'static str, name: &str, reason: String| UrdfError::NotPlanar {
        file: file.into(),
        what,
        name: name.into(),
        reason,
    };
    let unsupported = |what: &'static str, name: &str, reason: String| UrdfError::Unsupported {
        file: file.into(),
        what,
        name: name.into(),
        reason,
    };
    use urdf_rs::JointType as J;
    // joint kinds first: these are refused whatever the plane
    for j in &robot.joints {
        match j.joint_type {
            J::Floating => return Err(not_planar(
                "joint",
                &j.name,
                "a floating joint has six freedoms; tiptoe's joints each have one, in the plane"
                    .into(),
            )),
            J::Spherical => {
                return Err(not_planar(
                    "joint",
                    &j.name,
                    "a ball (spherical) joint turns about three axes; a planar joint turns about \
                     the plane's normal only"
                        .into(),
                ))
            }
            J::Planar => {
                return Err(unsupported(
                    "joint",
                    &j.name,
                    "a URDF planar joint has two translational freedoms; tiptoe's joints have one \
                     (use two prismatic joints)"
                        .into(),
                ))
            }
            _ => {}
        }
        if j.mimic.is_some() {
            return Err(unsupported(
                "joint",
                &j.name,
                "a mimic joint is a kinematic constraint; tiptoe's models are trees of independent \
                 joints"
                    .into(),
            ));
        }
    }
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    for j in &robot.joints {
        for l in [&j.parent.link, &j.child.link] {
            if !link_index.contains_key(l.as_str()) {
                return Err(UrdfError::Read {
                    file: file.into(),
                    reason: format!(
                        "joint {:?} names the link {l:?}, which is not defined",
                        j.name
                    ),
                });
            }
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !robot.joints.iter().any(|j| j.child.link == *l))
        .collect();
    if roots.len() != 1 {
        return Err(unsupported(
            "robot",
            &robot.name,
            format!(
                "a model is one tree standing on the ground; the links {roots:?} are roots (no \
                 joint has them as its child)"
            ),
        ));
    }
    let root = roots[0];
    // world frames at q = 0, parents before children
    let mut frames: HashMap<&str, Frame> = HashMap::new();
    frames.insert(
        root,
        Frame {
            p: Vector3::zeros(),
            R: Matrix3::identity(),
        },
    );
    let mut order: Vec<usize> = Vec::new(); // joints, parents first
    let mut frontier = vec![root];
    while let Some(l) = frontier.pop() {
        for (k, j) in robot.joints.iter().enumerate() {
            if j.parent.link == l {
                let pf = frames[l];
                let o = &j.origin;
                let f = Frame {
                    p: pf.p + pf.R * Vector3::from(o.xyz.0),
                    R: pf.R * rpy(&o.rpy.0),
                };
                frames.insert(j.child.link.as_str(), f);
                order.push(k);
                frontier.push(j.child.link.as_str());
            }
        }
    }
    if frames.len() != robot.links.len() {
        return Err(unsupported(
            "robot",
            &robot.name,
            "the joints form a loop or a link is joined twice; tiptoe's models are trees".into(),
        ));
    }
    let world_axis = |k: usize| -> Vector3<f64> {
        let j = &robot.joints[k];
        let a = Vector3::from(j.axis.xyz.0);
        let a = if a.norm() > 0.0 { a / a.norm() } else { a };
        frames[j.child.link.as_str()].R * a
    };
    let turning = |k: usize| matches!(robot.joints[k].joint_type, J::Revolute | J::Continuous);
    // the plane
    let plane = match plane {
        Some(p) => p,
        None => {
            let mut found: Option<(Plane, &str)> = None;
            for &k in order.iter().filter(|&&k| turning(k)) {
                let a = world_axis(k);
                let name = robot.joints[k].name.as_str();
                let p = if (a.y.abs() - 1.0).abs() < TOL {
                    Plane::XZ
                } else if (a.z.abs() - 1.0).abs() < TOL {
                    Plane::XY
                } else if (a.x.abs() - 1.0).abs() < TOL {
                    Plane::YZ
                } else {
                    return Err(not_planar(
                        "joint",
                        name,
                        format!(
                            "its axis ({:.4}, {:.4}, {:.4}) in the robot's frame is along none of \
                             x, y, z, so no plane xz, xy or yz is normal to it (give --plane to check \
                             against one)",
                            a.x, a.y, a.z
                        ),
                    ));
                };
                match found {
                    None => found = Some((p, name)),
                    Some((q, first)) if q != p => {
                        return Err(not_planar(
                            "joint",
                            name,
                            format!(
                                "it turns in the {p} plane but joint {first:?} in the {q} plane"
                            ),
                        ))
                    }
                    _ => {}
                }
            }
            found.map(|(p, _)| p).ok_or_else(|| {
                unsupported("robot", &robot.name, "it has no revolute joint".into())
            })?
        }
    };
    let n = plane.normal();
    let (ex, ey) = plane.basis();
    let mut notes = Vec::new();
    // every frame must turn about n only
    for l in &robot.links {
        let f = frames[l.name.as_str()];
        if (f.R * n - n).norm() > TOL {
            return Err(not_planar(
                "link",
                &l.name,
                format!(
                    "its frame is tilted out of the {plane} plane (the joint origins' rpy turn it \
                     about an axis other than the normal)"
                ),
            ));
        }
    }
    let angle_of = |R: &Matrix3<f64>| {
        let v = R * ex;
        v.dot(&ey).atan2(v.dot(&ex))
    };
    let planar = |v: &Vector3<f64>| [v.dot(&ex), v.dot(&ey)];
    // axes against the plane
    let mut flipped = Vec::new();
    for &k in &order {
        let j = &robot.joints[k];
        let a = world_axis(k);
        match j.joint_type {
            J::Revolute | J::Continuous => {
                let c = a.dot(&n);
                if (c.abs() - 1.0).abs() > TOL {
                    return Err(not_planar(
                        "joint",
                        &j.name,
                        format!(
                            "its axis ({:.4}, {:.4}, {:.4}) is not normal to the {plane} plane",
                            a.x, a.y, a.z
                        ),
                    ));
                }
                if c < 0.0 {
                    flipped.push(j.name.clone());
                }
            }
            J::Prismatic if a.dot(&n).abs() > TOL => {
                return Err(not_planar(
                    "joint",
                    &j.name,
                    format!(
                        "its sliding axis ({:.4}, {:.4}, {:.4}) leaves the {plane} plane",
                        a.x, a.y, a.z
                    ),
                ));
            }
            _ => {}
        }
    }
    // the plane's offset: the support joint's origin
    let moving_from = |l: &str| -> Vec<usize> {
        order
            .iter()
            .copied()
            .filter(|&k| robot.joints[k].parent.link == l && robot.joints[k].joint_type != J::Fixed)
            .collect()
    };
    // the ground: the root and every link fixed to it
    let fixed_children = |l: &str| -> Vec<usize> {
        order
            .iter()
            .copied()
            .filter(|&k| robot.joints[k].parent.link == l && robot.joints[k].joint_type == J::Fixed)
            .collect()
    };
    let mut ground_links = vec![root.to_string()];
    let mut i = 0;
    while i < ground_links.len() {
        for k in fixed_children(&ground_links[i].clone()) {
            ground_links.push(robot.joints[k].child.link.clone());
        }
        i += 1;
    }
    let support: Vec<usize> = ground_links.iter().flat_map(|l| moving_from(l)).collect();
    if support.len() != 1 {
        return Err(unsupported(
            "robot",
            &robot.name,
            format!(
                "tiptoe's robots touch the ground at one point by one passive revolute joint; {} \
                 moving joints leave the ground ({:?})",
                support.len(),
                support
                    .iter()
                    .map(|&k| robot.joints[k].name.as_str())
                    .collect::<Vec<_>>()
            ),
        ));
    }
    if !turning(support[0]) {
        return Err(unsupported(
            "joint",
            &robot.joints[support[0]].name,
            "the support joint (joint 1) must be revolute or continuous: the robot balances on a \
             point"
                .into(),
        ));
    }
    let p0 = frames[robot.joints[support[0]].child.link.as_str()].p;
    let ground_mass: f64 = ground_links
        .iter()
        .map(|l| robot.links[link_index[l.as_str()]].inertial.mass.value)
        .sum();
    if ground_mass > 0.0 {
        notes.push(format!(
            "the ground ({}) has a mass of {ground_mass} kg: ignored (it does not move)",
            ground_links.join(", ")
        ));
    }
    // bodies in tree order: each moving joint and the links fixed to its child
    let mut bodies: Vec<BodySpec> = Vec::new();
    let mut body_of_link: HashMap<String, usize> = HashMap::new(); // link -> body index (0-based)
    let mut effort_limits = Vec::new();
    let mut ignored: Vec<String> = Vec::new();
    let moving: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&k| robot.joints[k].joint_type != J::Fixed)
        .collect();
    for (b, &k) in moving.iter().enumerate() {
        let j = &robot.joints[k];
        let child = j.child.link.as_str();
        for l in std::iter::once(child.to_string()).chain(fixed_descendants(&robot, child)) {
            body_of_link.insert(l, b);
        }
    }
    for (b, &k) in moving.iter().enumerate() {
        let j = &robot.joints[k];
        let child = j.child.link.as_str();
        let jf = frames[child];
        let theta = angle_of(&jf.R);
        // the parent body (or the ground) and its frame
        let (parent_name, pf) = if ground_links.contains(&j.parent.link) {
            (
                "ground".to_string(),
                Frame {
                    p: Vector3::zeros(),
                    R: Matrix3::identity(),
                },
            )
        } else {
            let pb = body_of_link[j.parent.link.as_str()];
            let pk = moving[pb];
            let pl = robot.joints[pk].child.link.as_str();
            (pl.to_string(), frames[pl])
        };
        let off = (jf.p - p0).dot(&n);
        if off.abs() > TOL {
            notes.push(format!(
                "joint {:?}'s origin is {:.4} m off the plane of the support joint: ignored \
                 (it does not change planar motion)",
                j.name,
                off.abs()
            ));
        }
        let ptheta = angle_of(&pf.R);
        let d = planar(&(jf.p - pf.p));
        let (c, s) = (ptheta.cos(), ptheta.sin());
        let at = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
        let joint = match j.joint_type {
            J::Prismatic => {
                let a = planar(&world_axis(k));
                let (ct, st) = (theta.cos(), theta.sin());
                let local = [ct * a[0] + st * a[1], -st * a[0] + ct * a[1]];
                if (local[0].abs() - 1.0).abs() < TOL {
                    if local[0] < 0.0 {
                        flipped.push(j.name.clone());
                    }
                    Joint::PrismaticX
                } else if (local[1].abs() - 1.0).abs() < TOL {
                    if local[1] < 0.0 {
                        flipped.push(j.name.clone());
                    }
                    Joint::PrismaticY
                } else {
                    return Err(unsupported(
                        "joint",
                        &j.name,
                        format!(
                            "its sliding axis ({:.4}, {:.4}) in its own frame is along neither \
                             the frame's x nor its y; tiptoe's prismatic joints slide along one \
                             of them (turn the joint's origin so that it does)",
                            local[0], local[1]
                        ),
                    ));
                }
            }
            _ => Joint::Revolute,
        };
        // mass, CoM and inertia about n of the child link and the links fixed to it
        let mut parts = Vec::new();
        for l in std::iter::once(child.to_string()).chain(fixed_descendants(&robot, child)) {
            let link = &robot.links[link_index[l.as_str()]];
            let lf = frames[l.as_str()];
            let inn = &link.inertial;
            let m = inn.mass.value;
            if m == 0.0 {
                continue;
            }
            // the inertia tensor may be turned any way: only its component about n is used
            let Rin = lf.R * rpy(&inn.origin.rpy.0);
            let c = lf.p + lf.R * Vector3::from(inn.origin.xyz.0);
            let off = (c - p0).dot(&n);
            if off.abs() > TOL {
                return Err(not_planar(
                    "link",
                    &l,
                    format!(
                        "its centre of mass is {:.4} m off the {plane} plane of the joints: \
                         gravity on it would twist the joints out of the plane",
                        off.abs()
                    ),
                ));
            }
            let i = &inn.inertia;
            let I = Matrix3::new(
                i.ixx, i.ixy, i.ixz, //
                i.ixy, i.iyy, i.iyz, //
                i.ixz, i.iyz, i.izz,
            );
            let In = (n.transpose() * Rin * I * Rin.transpose() * n)[(0, 0)];
            parts.push(Part {
                mass: m,
                com: c,
                In,
            });
        }
        let mass: f64 = parts.iter().map(|p| p.mass).sum();
        let com_w = if mass > 0.0 {
            parts
                .iter()
                .fold(Vector3::zeros(), |acc, p| acc + p.com * p.mass)
                / mass
        } else {
            jf.p
        };
        let inertia: f64 = parts
            .iter()
            .map(|p| {
                let d = planar(&(p.com - com_w));
                p.In + p.mass * (d[0] * d[0] + d[1] * d[1])
            })
            .sum();
        let dc = planar(&(com_w - jf.p));
        let (ct, st) = (theta.cos(), theta.sin());
        let com = [ct * dc[0] + st * dc[1], -st * dc[0] + ct * dc[1]];
        // the link's far end for drawings: its one moving child joint, if it has exactly one
        let kids: Vec<usize> = moving
            .iter()
            .copied()
            .filter(|&kk| body_of_link.get(robot.joints[kk].parent.link.as_str()) == Some(&b))
            .collect();
        let tip = (kids.len() == 1).then(|| {
            let d = planar(&(frames[robot.joints[kids[0]].child.link.as_str()].p - jf.p));
            [ct * d[0] + st * d[1], -st * d[0] + ct * d[1]]
        });
        bodies.push(BodySpec {
            name: child.to_string(),
            parent: parent_name,
            joint,
            at,
            angle: theta - ptheta,
            mass,
            com,
            inertia,
            tip,
        });
        // limits and dynamics
        let lim = &j.limit;
        if b == 0 {
            if lim.effort.is_finite() && lim.effort > 0.0 && j.joint_type == J::Revolute {
                ignored.push(format!("{:?}: effort limit (joint 1 is passive)", j.name));
            }
        } else if lim.effort.is_finite() && lim.effort > 0.0 {
            effort_limits.push((b + 1, lim.effort));
        }
        if j.joint_type != J::Continuous
            && (lim.lower.is_finite() || lim.upper.is_finite())
            && (lim.lower != 0.0 || lim.upper != 0.0)
        {
            ignored.push(format!(
                "{:?}: position limits [{}, {}]",
                j.name, lim.lower, lim.upper
            ));
        }
        if lim.velocity.is_finite() && lim.velocity > 0.0 {
            ignored.push(format!("{:?}: velocity limit {}", j.name, lim.velocity));
        }
        if let Some(dy) = &j.dynamics {
            if dy.damping != 0.0 || dy.friction != 0.0 {
                ignored.push(format!(
                    "{:?}: damping {} and friction {}",
                    j.name, dy.damping, dy.friction
                ));
            }
        }
    }
    for f in &flipped {
        notes.push(format!(
            "joint {f:?} turns (or slides) against tiptoe's positive sense in this plane: its \
             tiptoe coordinate is minus the URDF's"
        ));
    }
    notes.push(format!(
        "joint 1 (the passive support) is {:?}; gravity 9.81 m/s² along -{} (URDF files give none)",
        robot.joints[support[0]].name,
        match plane {
            Plane::XZ | Plane::YZ => "z",
            Plane::XY => "y",
        }
    ));
    if !effort_limits.is_empty() {
        notes.push(
            "kept: the effort limits of the actuated joints, as the scenario's torque limits \
             ([[actuator]] below)"
                .into(),
        );
    }
    if !ignored.is_empty() {
        notes.push(format!(
            "ignored (tiptoe's model has no place for them): {}",
            ignored.join("; ")
        ));
    }
    let model = Model::new(&robot.name, 9.81, &bodies, file)
        .map_err(|e| UrdfError::Model(e.to_string()))?;
    Ok(UrdfImport {
        model,
        plane,
        notes,
        effort_limits,
    })
}

/// The links fixed (by chains of fixed joints) below `link`.
fn fixed_descendants(robot: &urdf_rs::Robot, link: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![link.to_string()];
    while let Some(l) = stack.pop() {
        for j in &robot.joints {
            if j.parent.link == l && j.joint_type == urdf_rs::JointType::Fixed {
                out.push(j.child.link.clone());
                stack.push(j.child.link.clone());
            }
        }
    }
    out
}
