//! Robot model files: TOML, or the same schema in JSON.
//!
//! ```toml
//! name = "flywheel on a stick"
//! gravity = 9.81            # m/s^2 along -y (optional, default 9.81)
//!
//! [[body]]
//! name = "stick"
//! parent = "ground"         # the one body on the support point: passive joint 1
//! joint = "revolute"        # "revolute" | "prismatic-x" | "prismatic-y"
//! at = [0.0, 0.0]           # joint position in the parent's frame at q = 0 (m), default [0, 0]
//! angle = 0.0               # joint frame rotation relative to the parent's frame (rad), default 0
//! mass = 1.0                # kg
//! com = [0.0, 0.5]          # CoM in this body's frame (m), default [0, 0]
//! inertia = 0.0             # about the CoM (kg m^2), default 0
//! tip = [0.0, 1.0]          # optional: far end of the link, for drawing and ground contact
//! ```
//!
//! Every key is checked by hand (rather than by a serde derive) so that each error names the file, the body
//! and the field, and suggests the key that was probably meant.
//!
//! A file with `[[loop]]` joints (and `passive = true` bodies) describes a mechanism with kinematic loops,
//! which [`crate::LoopModel`] reads (its module, [`crate::loops`], parses the loop tables); this reader
//! refuses it with a message that says so.

use crate::error::{Error, Result};
use crate::model::{BodySpec, Joint, Model};
use serde_json::Value;
use std::path::Path;

const TOP_KEYS: &[&str] = &["name", "gravity", "body", "description"];
const BODY_KEYS: &[&str] = &[
    "name", "parent", "joint", "at", "angle", "mass", "com", "inertia", "tip",
];

impl Model {
    /// Read a model file (`.json` is read as JSON, anything else as TOML).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model> {
        let (value, source) = read_value(path.as_ref())?;
        from_value(&value, &source)
    }

    /// The model as a model file (TOML) that reads back to the same model.
    pub fn to_toml_string(&self) -> String {
        let mut s = format!("name = {:?}\ngravity = {:?}\n", self.name, self.gravity);
        for b in self.body_specs() {
            s.push_str(&format!(
                "\n[[body]]\nname = {:?}\nparent = {:?}\njoint = {:?}\nat = [{:?}, {:?}]\nangle = {:?}\nmass = {:?}\ncom = [{:?}, {:?}]\ninertia = {:?}\n",
                b.name, b.parent, b.joint.name(), b.at[0], b.at[1], b.angle, b.mass, b.com[0], b.com[1], b.inertia
            ));
            if let Some(t) = b.tip {
                s.push_str(&format!("tip = [{:?}, {:?}]\n", t[0], t[1]));
            }
        }
        s
    }

    /// Parse a TOML model; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Model> {
        from_value(&toml_value(text, source)?, source)
    }

    /// Parse a JSON model; `source` names it in errors. A key given twice in one object is an
    /// error (JSON parsers differ on which one wins; TOML forbids it).
    pub fn from_json_str(text: &str, source: &str) -> Result<Model> {
        from_value(&json_value(text, source)?, source)
    }
}

/// A model file's text as a JSON value (`.json` read as JSON, anything else as TOML), and its name.
pub(crate) fn read_value(path: &Path) -> Result<(Value, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let source = path.display().to_string();
    let value = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        json_value(&text, &source)?
    } else {
        toml_value(&text, &source)?
    };
    Ok((value, source))
}

/// TOML text as a JSON value, with TOML's non-finite numbers marked ([`toml_to_json`]).
pub(crate) fn toml_value(text: &str, source: &str) -> Result<Value> {
    let value: toml::Value = toml::from_str(text).map_err(|e| Error::Syntax {
        source_name: source.to_string(),
        location: String::new(),
        reason: format!("not valid TOML: {}", e.to_string().trim_end()),
    })?;
    // checked before the conversion, which brings in the marker of non-finite numbers
    if let Some(s) = find_nul_toml(&value) {
        return Err(nul_error(&s, source));
    }
    Ok(toml_to_json(value))
}

/// JSON text as a value, every key of an object given once.
pub(crate) fn json_value(text: &str, source: &str) -> Result<Value> {
    let json: Strict = serde_json::from_str(text).map_err(|e| Error::Syntax {
        source_name: source.to_string(),
        location: String::new(),
        reason: format!("not valid JSON: {e}"),
    })?;
    if let Some(s) = find_nul(&json.0) {
        return Err(nul_error(&s, source));
    }
    Ok(json.0)
}

/// A JSON value read with every key of an object checked to be given once.
struct Strict(Value);

impl<'de> serde::Deserialize<'de> for Strict {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Strict, D::Error> {
        d.deserialize_any(StrictVisitor).map(Strict)
    }
}

struct StrictVisitor;

impl<'de> serde::de::Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> std::result::Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_u64<E>(self, v: u64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_f64<E>(self, v: f64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_str<E>(self, v: &str) -> std::result::Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> std::result::Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> std::result::Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(
        self,
        mut seq: A,
    ) -> std::result::Result<Value, A::Error> {
        let mut v = Vec::new();
        while let Some(Strict(x)) = seq.next_element()? {
            v.push(x);
        }
        Ok(Value::Array(v))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        mut map: A,
    ) -> std::result::Result<Value, A::Error> {
        let mut out = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let Strict(v) = map.next_value()?;
            if let Some(first) = out.get(&key) {
                return Err(serde::de::Error::custom(format!(
                    "the key `{key}` is given twice in one object (first {first}, then {v}); give it once"
                )));
            }
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

/// The first string (value or key) holding the NUL character, which no model file has a use for;
/// refusing it keeps the internal marker of non-finite TOML numbers ([`NON_FINITE`]) out of reach of
/// input.
fn find_nul(v: &Value) -> Option<String> {
    match v {
        Value::String(s) if s.contains('\0') => Some(s.clone()),
        Value::Array(a) => a.iter().find_map(find_nul),
        Value::Object(o) => o.iter().find_map(|(k, v)| {
            if k.contains('\0') {
                Some(k.clone())
            } else {
                find_nul(v)
            }
        }),
        _ => None,
    }
}

/// As [`find_nul`], for TOML.
fn find_nul_toml(v: &toml::Value) -> Option<String> {
    match v {
        toml::Value::String(s) if s.contains('\0') => Some(s.clone()),
        toml::Value::Array(a) => a.iter().find_map(find_nul_toml),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
            if k.contains('\0') {
                Some(k.clone())
            } else {
                find_nul_toml(v)
            }
        }),
        _ => None,
    }
}

fn nul_error(s: &str, source: &str) -> Error {
    Error::Syntax {
        source_name: source.to_string(),
        location: String::new(),
        reason: format!(
            "the text {s:?} holds the NUL character (\\u0000), which a model file has no use for"
        ),
    }
}

/// TOML to JSON values, keeping TOML's `nan` and `inf` (which JSON cannot hold) as the marker strings
/// that [`number`] reads back, so that `Model::new` can report them as non-finite.
fn toml_to_json(v: toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(f) if f.is_finite() => Value::from(f),
        toml::Value::Float(f) => Value::String(format!("{NON_FINITE}{f}")),
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(a.into_iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => {
            Value::Object(t.into_iter().map(|(k, v)| (k, toml_to_json(v))).collect())
        }
    }
}

const NON_FINITE: &str = "\u{0}non-finite:";

/// Levenshtein distance, for "did you mean" hints.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

pub(crate) fn unknown_key(key: &str, allowed: &[&str]) -> String {
    let best = allowed.iter().min_by_key(|k| distance(key, k));
    match best {
        Some(b) if distance(key, b) <= 2 => format!("unknown key `{key}` (did you mean `{b}`?)"),
        _ => format!("unknown key `{key}`; the keys are: {}", allowed.join(", ")),
    }
}

/// What a tree's reader says of a file with [[loop]] joints.
const LOOPS_NEED_LOOP_MODEL: &str = "this file describes a mechanism with kinematic loops ([[loop]]); \
     `tiptoe inspect` and `tiptoe design` read it (tiptoe_core::LoopModel), while the simulator, the \
     controllers and the animations take kinematic trees only";

/// The tree of a model file's value (no `loop` key, no `passive` body key).
pub(crate) fn from_value(v: &Value, source: &str) -> Result<Model> {
    let syntax = |location: String, reason: String| Error::Syntax {
        source_name: source.to_string(),
        location,
        reason,
    };
    let top = v
        .as_object()
        .ok_or_else(|| syntax(String::new(), "the model must be a table of keys".into()))?;
    for k in top.keys() {
        if k == "loop" {
            return Err(syntax(String::new(), LOOPS_NEED_LOOP_MODEL.into()));
        }
        if !TOP_KEYS.contains(&k.as_str()) {
            return Err(syntax(String::new(), unknown_key(k, TOP_KEYS)));
        }
    }
    let name = match top.get("name") {
        None => Path::new(source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "robot".into()),
        Some(Value::String(s)) => s.clone(),
        Some(other) => {
            return Err(syntax(
                String::new(),
                format!("`name` must be a string, got {other}"),
            ))
        }
    };
    let gravity = match top.get("gravity") {
        None => 9.81,
        Some(g) => number(g).ok_or_else(|| {
            syntax(
                String::new(),
                format!("`gravity` must be a number, got {g}"),
            )
        })?,
    };
    let bodies = match top.get("body") {
        Some(Value::Array(a)) => a,
        None => {
            return Err(syntax(
                String::new(),
                "no bodies: add [[body]] tables".into(),
            ))
        }
        Some(_) => {
            return Err(syntax(
                String::new(),
                "`body` must be an array of tables ([[body]])".into(),
            ))
        }
    };
    let mut specs = Vec::with_capacity(bodies.len());
    for (k, b) in bodies.iter().enumerate() {
        specs.push(body_spec(b, k + 1, source)?);
    }
    Model::new(&name, gravity, &specs, source)
}

/// A number, accepting TOML integers; NaN and infinities are caught later by `Model::new` (TOML can spell
/// them), JSON cannot produce them.
pub(crate) fn number(v: &Value) -> Option<f64> {
    match v {
        Value::String(s) => s.strip_prefix(NON_FINITE).and_then(|x| x.parse().ok()),
        _ => v.as_f64(),
    }
}

fn body_spec(v: &Value, index: usize, source: &str) -> Result<BodySpec> {
    let obj = v.as_object();
    let name = obj
        .and_then(|o| o.get("name"))
        .and_then(|n| n.as_str())
        .unwrap_or("")
        .to_string();
    let bad = |field: &str, reason: String| Error::InvalidBody {
        source_name: source.to_string(),
        index,
        body: name.clone(),
        field: field.to_string(),
        reason,
    };
    let obj = obj.ok_or_else(|| bad("", "each body must be a table".into()))?;
    for k in obj.keys() {
        if k == "passive" {
            return Err(bad(
                k,
                "only a mechanism with [[loop]] joints has passive joints besides joint 1 (the \
                 support, passive already)"
                    .into(),
            ));
        }
        if !BODY_KEYS.contains(&k.as_str()) {
            return Err(bad(k, unknown_key(k, BODY_KEYS)));
        }
    }
    let string = |field: &str| -> Result<String> {
        match obj.get(field) {
            Some(Value::String(s)) => Ok(s.clone()),
            Some(other) => Err(bad(field, format!("must be a string, got {other}"))),
            None => Err(bad(field, "is required".into())),
        }
    };
    let scalar = |field: &str, default: Option<f64>| -> Result<f64> {
        match obj.get(field) {
            None => default.ok_or_else(|| bad(field, "is required".into())),
            Some(x) => number(x).ok_or_else(|| bad(field, format!("must be a number, got {x}"))),
        }
    };
    let pair = |field: &str| -> Result<Option<[f64; 2]>> {
        match obj.get(field) {
            None => Ok(None),
            Some(Value::Array(a)) if a.len() == 2 => {
                let x = number(&a[0])
                    .ok_or_else(|| bad(field, format!("x must be a number, got {}", a[0])))?;
                let y = number(&a[1])
                    .ok_or_else(|| bad(field, format!("y must be a number, got {}", a[1])))?;
                Ok(Some([x, y]))
            }
            Some(other) => Err(bad(
                field,
                format!("must be a pair [x, y] of numbers, got {other}"),
            )),
        }
    };
    let name_s = string("name")?;
    let parent = string("parent")?;
    let joint_s = string("joint")?;
    let joint = Joint::from_name(&joint_s).ok_or_else(|| {
        bad(
            "joint",
            format!("unknown joint type {joint_s:?}; the types are \"revolute\", \"prismatic-x\", \"prismatic-y\""),
        )
    })?;
    Ok(BodySpec {
        name: name_s,
        parent,
        joint,
        at: pair("at")?.unwrap_or([0.0, 0.0]),
        angle: scalar("angle", Some(0.0))?,
        mass: scalar("mass", None)?,
        com: pair("com")?.unwrap_or([0.0, 0.0]),
        inertia: scalar("inertia", Some(0.0))?,
        tip: pair("tip")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "flywheel on a stick"
[[body]]
name = "stick"
parent = "ground"
joint = "revolute"
mass = 1.0
com = [0.0, 0.5]
[[body]]
name = "flywheel"
parent = "stick"
joint = "revolute"
at = [0.0, 1.0]
mass = 1.0
inertia = 0.25
"#;

    fn err(text: &str) -> String {
        Model::from_toml_str(text, "robot.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn good_file_parses_in_toml_and_json() {
        let m = Model::from_toml_str(GOOD, "robot.toml").unwrap();
        assert_eq!(m.dof(), 2);
        assert_eq!(m.parent[2], 1);
        let json = serde_json::to_string(
            &serde_json::to_value(toml::from_str::<toml::Value>(GOOD).unwrap()).unwrap(),
        )
        .unwrap();
        let mj = Model::from_json_str(&json, "robot.json").unwrap();
        assert_eq!(mj.mass, m.mass);
        assert_eq!(mj.at, m.at);
    }

    #[test]
    fn each_mistake_is_named() {
        let cases: &[(&str, &str, &[&str])] = &[
            (
                "mass = 1.0\ninertia = 0.25",
                "mass = -1.0\ninertia = 0.25",
                &["robot.toml", "body 2", "flywheel", "mass", "-1"],
            ),
            ("inertia = 0.25", "inertia = -0.25", &["body 2", "inertia"]),
            (
                "inertia = 0.25",
                "inertia = nan",
                &["body 2", "inertia", "finite"],
            ),
            (
                "inertia = 0.25",
                "inertai = 0.25",
                &["body 2", "inertai", "did you mean `inertia`"],
            ),
            (
                "parent = \"stick\"",
                "parent = \"stik\"",
                &["body 2", "parent", "unknown parent"],
            ),
            (
                "parent = \"stick\"",
                "parent = \"ground\"",
                &["body 2", "second body on the ground"],
            ),
            (
                "joint = \"revolute\"\nat",
                "joint = \"hinge\"\nat",
                &["body 2", "joint", "unknown joint type \"hinge\""],
            ),
            (
                "mass = 1.0\ninertia",
                "mass = \"heavy\"\ninertia",
                &["body 2", "mass", "must be a number"],
            ),
            (
                "name = \"flywheel on",
                "nam = \"flywheel on",
                &["robot.toml", "unknown key `nam`"],
            ),
        ];
        for (from, to, needles) in cases {
            assert!(GOOD.contains(from), "{from}");
            let msg = err(&GOOD.replacen(from, to, 1));
            for n in *needles {
                assert!(msg.contains(n), "message {msg:?} lacks {n:?}");
            }
        }
    }

    #[test]
    fn written_model_reads_back_identical() {
        let m = Model::random_tree(7, 9).unwrap();
        let back = Model::from_toml_str(&m.to_toml_string(), "<written>").unwrap();
        assert_eq!(back.body_specs(), m.body_specs());
        assert_eq!(back.gravity, m.gravity);
    }

    #[test]
    fn parent_after_child_and_syntax_errors() {
        let text = r#"
[[body]]
name = "a"
parent = "ground"
joint = "revolute"
mass = 1
[[body]]
name = "b"
parent = "c"
joint = "revolute"
mass = 1
[[body]]
name = "c"
parent = "a"
joint = "revolute"
mass = 1
"#;
        let msg = err(text);
        assert!(msg.contains("comes after this body"), "{msg}");
        assert!(msg.contains("body 2"), "{msg}");
        let msg = err("[[body]\nname = ");
        assert!(
            msg.contains("robot.toml") && msg.contains("not valid TOML"),
            "{msg}"
        );
        let msg = Model::from_json_str("{\"body\": [{\"name\": 3}]}", "r.json")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("r.json") && msg.contains("name"), "{msg}");
        let e = Model::from_file("/nonexistent/robot.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/robot.toml"), "{e}");
    }
}
