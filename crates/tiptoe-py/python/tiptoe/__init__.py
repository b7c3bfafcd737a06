"""tiptoe: robots that balance on a single point of support.

Python bindings of the Rust library that implements R. Featherstone, "A Simple Model of Balancing in
the Plane and a Simple Preview Balance Controller" (IJRR 2017): the balance model (Y1, Y2, Tc, Gv),
the four-term balance controller designed by pole placement, and the simulator that reruns the
paper's experiments. Every number is computed by the same code as the ``tiptoe`` command, and every
error of the library arrives as a :class:`TiptoeError` (a ``ValueError``) with the CLI's message.

Conventions (as python-control and MATLAB):

* transfer functions ``{"num": [...], "den": [...]}`` in descending powers of s: pass them to
  ``control.tf(num, den)`` as they are;
* state-space models ``{"A", "B", "C", "D"}`` as numpy arrays for ``control.ss(A, B, C, D)``;
* the gains follow Eq 27, ``L⃛ = kdd L̈ + kd L̇ + kL L + kq (y2 - u)`` (all negative for a stable
  design); python-control's ``v = -K x`` on ``design(...)["state_space"]["plant"]`` has
  ``K = -[kdd, kd, kL, kq]``;
* SI units; a quantity's unit follows its joint (rad or m) — see ``design(...)["units"]`` and the
  ``columns`` descriptions.
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from ._tiptoe import Controller, LoopModel, Model, TiptoeError, __version__
from ._tiptoe import design as _design
from ._tiptoe import design_loops as _design_loops
from ._tiptoe import simulate as _simulate
from ._tiptoe import sweep as _sweep

__all__ = [
    "Controller",
    "LoopModel",
    "Model",
    "Simulation",
    "SweepResult",
    "TiptoeError",
    "design",
    "inspect",
    "load_model",
    "simulate",
    "sweep",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


def load_model(source: Union[PathLike, Mapping[str, Any]]) -> Model:
    """A robot model from a model file (TOML or JSON) or from a dict with the model file's schema.

    >>> m = load_model({"body": [{"name": "stick", "parent": "ground", "joint": "revolute",
    ...                           "mass": 1.0, "com": [0.0, 0.5]}]})
    """
    if isinstance(source, Mapping):
        return Model.from_json(json.dumps(source), "<dict>")
    return Model.from_file(os.fspath(source))


def _model(model: Union[Model, PathLike, Mapping[str, Any]]) -> Model:
    return model if isinstance(model, Model) else load_model(model)


def inspect(
    model: Union[Model, LoopModel, PathLike, Mapping[str, Any]],
    q: Optional[Sequence[float]] = None,
    qd: Optional[Sequence[float]] = None,
    *,
    y2: Optional[Sequence[float]] = None,
    balanced: bool = False,
) -> dict:
    """H and C (numpy, joint 0 first, Eq 8) and the balance model (Y1, Y2, Y3, Tc, Gv, ...) at a state.

    Raises :class:`TiptoeError` where the balance model does not exist (e.g. the CoM below the
    support), with the message ``tiptoe inspect`` prints. A :class:`LoopModel` gives its loop-closed
    H, C, G and g and its balance model, ``q`` and ``qd`` being its independent coordinates.
    """
    if isinstance(model, LoopModel):
        # a mechanism with kinematic loops: q and qd are its independent coordinates y1..ym
        return model.inspect(_vec(q), _vec(qd), _vec(y2), balanced)
    return _model(model).inspect(_vec(q), _vec(qd), _vec(y2), balanced)


def design(
    model: Union[Model, LoopModel, PathLike, Mapping[str, Any]],
    poles: str,
    zeros: str = "",
    q: Optional[Sequence[float]] = None,
    qd: Optional[Sequence[float]] = None,
    *,
    y2: Optional[Sequence[float]] = None,
    balanced: bool = False,
    filtered: bool = True,
    motion_poles: str = "-20,-20",
) -> dict:
    """The balance controller's design at one configuration: ``tiptoe design --json``'s object, with
    the state-space matrices and transfer-function coefficients as numpy arrays.

    ``poles`` like ``"-1/Tc,-20,-20,-20"``; ``zeros`` like ``"-20,-20"`` (Eq 39); ``filtered``
    chooses the loop with the acausal filter (Eq 40) or without (Eq 38). For a :class:`LoopModel`
    (a mechanism with kinematic loops), ``q`` and ``qd`` are its independent coordinates y1..ym.
    """
    if isinstance(model, LoopModel):
        # a mechanism with kinematic loops: q and qd are its independent coordinates y1..ym
        d = _design_loops(
            model, poles, zeros, _vec(q), _vec(qd), _vec(y2), balanced, filtered, motion_poles
        )
    else:
        d = _design(
            _model(model), poles, zeros, _vec(q), _vec(qd), _vec(y2), balanced, filtered,
            motion_poles,
        )
    for ss in d["state_space"].values():
        for k in ("A", "B", "C", "D"):
            ss[k] = np.asarray(ss[k], dtype=float)
    for k in ("tf", "tf_with_filter", "tf_without_filter", "tf_reduced"):
        d[k] = {p: np.asarray(d[k][p], dtype=float) for p in ("num", "den")}
    d["poles"] = np.array([complex(re, im) for re, im in d["poles"]])
    d["poles_requested"] = np.array([complex(re, im) for re, im in d["poles_requested"]])
    d["zeros"] = np.array([complex(re, im) for re, im in d["zeros"]])
    return d


class Simulation:
    """One scenario's run: ``trajectory`` (a pandas DataFrame when pandas is installed, else a numpy
    record array), ``columns`` (name, unit, meaning of each column), ``outcome``, ``metrics``
    (``metrics.json``'s object, the paper's claims measured) and, for scenarios with variants,
    ``variants`` (label → trajectory)."""

    def __init__(self, raw: dict, as_frame: Optional[bool]):
        self.scenario: str = raw["scenario"]
        self.metrics: dict = raw["metrics"]
        self.variants: dict = {}
        self.outcomes: dict = {}
        self.column_info: list = []
        for v in raw["variants"]:
            self.variants[v["label"]] = _table(v["columns"], v["data"], as_frame)
            self.outcomes[v["label"]] = v["outcome"]
            self.column_info = v["column_info"]
        first = raw["variants"][0]
        self.label: str = first["label"]
        self.trajectory = self.variants[self.label]
        self.outcome = self.outcomes[self.label]

    @property
    def columns(self) -> list:
        """Name, unit and meaning of every column of the trajectory."""
        return self.column_info

    def claims(self) -> list:
        """The paper's claims with our measured numbers (``metrics["paper"]``)."""
        return self.metrics.get("paper", [])

    def __repr__(self) -> str:
        return f"Simulation({self.scenario!r}, variants={list(self.variants)}, outcome={self.outcome!r})"


def _table(columns: list, data: np.ndarray, as_frame: Optional[bool]):
    if as_frame is None or as_frame:
        try:
            import pandas as pd  # noqa: PLC0415 - optional dependency

            return pd.DataFrame(data, columns=columns)
        except ImportError:
            if as_frame:
                raise
    return np.rec.fromarrays([data[:, k] for k in range(data.shape[1])], names=columns)


def simulate(
    scenario: Union[PathLike, Mapping[str, Any]],
    *,
    variant: Optional[str] = None,
    base_dir: Optional[PathLike] = None,
    as_frame: Optional[bool] = None,
) -> Simulation:
    """Run a scenario file (or a dict with the scenario file's schema; its model paths are relative
    to ``base_dir``, default the working directory) and return its :class:`Simulation`.

    ``variant`` runs only the variant with that label. ``as_frame``: ``None`` gives a pandas
    DataFrame when pandas is installed, else a numpy record array; ``True``/``False`` force one.
    """
    if isinstance(scenario, Mapping):
        base = os.fspath(base_dir) if base_dir is not None else os.getcwd()
        text = _to_toml(scenario)
        raw = _simulate(os.path.join(base, "<dict>.toml"), text, variant)
    else:
        raw = _simulate(os.fspath(scenario), None, variant)
    return Simulation(raw, as_frame)


class SweepResult:
    """A sweep's runs (``tiptoe sweep``): ``runs``, the table of ``runs.csv`` with one row per run (a
    pandas DataFrame when pandas is installed, else a numpy record array): ``run``, ``point``,
    ``sample``, ``seed_index``, one column per varied key (and ``sensors.seed`` with ``seeds``),
    ``outcome`` (``completed``, ``fell``, ``controller-failed``, ``diverged``, ``setup-error``,
    ``panicked``), ``stayed_up``, ``end_time`` (s, NaN if it completed), ``reason``, then the metrics
    (NaN where not measured); ``metrics`` (name, description, unit of each metric column);
    ``summary`` (``summary.json``'s object: the stayed-up fraction with its 95% Wilson interval,
    metric quantiles, per grid point); ``definition`` and ``hash`` (the sweep's, as in
    ``sweep.json``)."""

    def __init__(self, raw: dict, as_frame: Optional[bool]):
        self.scenario: str = raw["scenario"]
        self.hash: str = raw["hash"]
        self.summary: dict = raw["summary"]
        self.metrics: list = raw["metrics"]
        self.definition: dict = raw["definition"]
        names, cols = raw["names"], raw["columns"]
        self.runs = _columns_table(names, [cols[n] for n in names], as_frame)

    @property
    def stayed_up(self) -> dict:
        """Runs that stayed up: ``stayed_up``, ``runs``, ``fraction`` and ``ci95`` (Wilson)."""
        return self.summary["stayed_up"]

    def __repr__(self) -> str:
        su = self.stayed_up
        return (
            f"SweepResult({self.scenario!r}, {su['runs']} runs, stayed up {su['stayed_up']}, "
            f"hash {self.hash})"
        )


def _columns_table(names: list, values: list, as_frame: Optional[bool]):
    if as_frame is None or as_frame:
        try:
            import pandas as pd  # noqa: PLC0415 - optional dependency

            return pd.DataFrame({n: v for n, v in zip(names, values)}, columns=names)
        except ImportError:
            if as_frame:
                raise
    arrays = [np.asarray(v) if isinstance(v, np.ndarray) else np.array(v, dtype=object) for v in values]
    return np.rec.fromarrays(arrays, names=names)


def _vary_list(vary) -> list:
    """``vary`` as ``KEY=SPEC`` strings: a list of them, or a dict of key -> spec text or values."""
    if isinstance(vary, str):
        return [vary]
    if isinstance(vary, Mapping):
        out = []
        for k, v in vary.items():
            if isinstance(v, str):
                out.append(f"{k}={v}")
            elif isinstance(v, (list, tuple, np.ndarray)):
                out.append(f"{k}=" + ",".join(_toml_value(x) for x in v))
            else:
                out.append(f"{k}={_toml_value(v)}")
        return out
    return [str(v) for v in vary]


def sweep(
    spec: Union[PathLike, Mapping[str, Any]],
    *,
    vary: Union[Sequence[str], Mapping[str, Any]] = (),
    set: Union[Sequence[str], Mapping[str, Any]] = (),  # noqa: A002 - the CLI's --set
    variant: Optional[str] = None,
    samples: Optional[int] = None,
    seeds: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    out: Optional[PathLike] = None,
    base_dir: Optional[PathLike] = None,
    as_frame: Optional[bool] = None,
) -> SweepResult:
    """Run a scenario many times over varied keys, as ``tiptoe sweep``, on ``threads`` threads
    (default all cores), and return its :class:`SweepResult`.

    ``spec`` is a sweep file (with a ``[sweep]`` table), a scenario file, or a dict with the
    ``[sweep]`` table's keys (``scenario``, relative to ``base_dir``, default the working directory;
    ``vary``, ``set``, ``variant``, ``samples``, ``seeds``, ``seed``, ``metric``, ``title``).
    ``vary`` adds ``KEY=SPEC`` parameters (a grid ``"a:b:n"``, a list ``"a,b,c"``,
    ``"uniform(a,b)"``, ``"normal(m,s)"``, ``"loguniform(a,b)"``), also as a dict
    ``{"servo.rate": [100, 200]}``; ``set`` adds fixed ``KEY=VALUE`` overrides (or a dict);
    ``variant``, ``samples``, ``seeds`` and ``seed`` replace the file's, as the CLI's options do.
    With ``out`` the runs go through that sweep directory as the CLI's do (a rerun skips the runs
    on disk; ``runs.csv``, ``runs.parquet``, ``summary.json`` and the plots are written there);
    without it they run in memory. The rows do not depend on the thread count.
    """
    if isinstance(set, Mapping):
        fixed = [f"{k}={_toml_value(v)}" for k, v in set.items()]
    else:
        fixed = [set] if isinstance(set, str) else [str(x) for x in set]
    kwargs = dict(
        vary=_vary_list(vary),
        set=fixed,
        variant=variant,
        samples=samples,
        seeds=seeds,
        seed=seed,
        threads=0 if threads is None else int(threads),
        out=None if out is None else os.fspath(out),
    )
    if isinstance(spec, Mapping):
        table = dict(spec.get("sweep", spec)) if isinstance(spec.get("sweep"), Mapping) else dict(spec)
        if "scenario" in table:
            base = os.fspath(base_dir) if base_dir is not None else os.getcwd()
            table["scenario"] = os.path.join(base, os.fspath(table["scenario"]))
        raw = _sweep(None, json.dumps(table), **kwargs)
    else:
        raw = _sweep(os.fspath(spec), None, **kwargs)
    return SweepResult(raw, as_frame)


def _vec(v):
    return None if v is None else [float(x) for x in np.asarray(v, dtype=float).ravel()]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.floating, np.integer)):
        return repr(float(v)) if isinstance(v, (float, np.floating)) else str(int(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if v is None:
        raise TiptoeError("a scenario value is None: TOML has no null; leave the key out")
    raise TiptoeError(f"a scenario value of type {type(v).__name__} cannot be written as TOML")


def _to_toml(d: Mapping[str, Any], prefix: str = "") -> str:
    """A dict as TOML text: plain keys first, then tables, then arrays of tables."""
    lines, tables, arrays = [], [], []
    for k, v in d.items():
        if isinstance(v, Mapping):
            tables.append((k, v))
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{json.dumps(k)} = {_toml_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{prefix}{json.dumps(k)}"
        out += f"\n[{name}]\n" + _to_toml(v, name + ".")
    for k, v in arrays:
        name = f"{prefix}{json.dumps(k)}"
        for item in v:
            out += f"\n[[{name}]]\n" + _to_toml(item, name + ".")
    return out
