# %% [markdown]
# # The flywheel on a stick, from Python
#
# Design the paper's balance controller for the flywheel (§5), check it with python-control, simulate
# Fig 5 and plot it. Run from the repository root: `python crates/tiptoe-py/examples/flywheel_fig05.py
# [out.png]` (cells marked `# %%` run one by one in Jupyter or VS Code).

# %%
import sys

import matplotlib

if len(sys.argv) > 1:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import tiptoe

model = tiptoe.load_model("models/flywheel.toml")
b = tiptoe.inspect(model)
print(f"Y1 = {b['Y1']:g} {b['units']['Y1']}, Y2 = {b['Y2']:g} {b['units']['Y2']}, Tc = {b['Tc']:g} s")

# %% The design of §6.1: one pole at -1/Tc, three at -20 rad/s, two zeros at -20 (Eq 39)
d = tiptoe.design(model, "-1/Tc,-20,-20,-20", "-20,-20")
print("gains (Eq 27, L⃛ = kdd L̈ + kd L̇ + kL L + kq (y2 - u)):", {k: round(d[k], 3) for k in ("kdd", "kd", "kL", "kq")})
print("qc -> q2:", d["transfer_function_reduced"], "| step info:", {k: round(v, 4) for k, v in d["step_info"].items()})

# %% The same loop in python-control, from the exported coefficients (descending powers of s)
try:
    import control

    G = control.tf(d["tf"]["num"], d["tf"]["den"])
    print("python-control: poles", np.round(G.poles(), 3), "DC gain", control.dcgain(G))
except ImportError:
    print("(python-control not installed: skipping the cross-check)")

# %% Fig 5: tracking ramps and a sine with the preview filter
run = tiptoe.simulate("scenarios/fig05-tracking.toml")
tr = run.trajectory
# each claim carries its unit (the delays are stated in ms, as the paper states them)
print(run, "| delays:", [f"{c['ours']:.1f} {c['unit']}" for c in run.claims() if c["quantity"].startswith("delay")])

# %%
units = {c["name"]: c["unit"] for c in run.columns}
fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
a1.plot(tr["t"], tr["y2c"], "k--", lw=1, label="command $q_c$")
a1.plot(tr["t"], tr["qf"], label="filtered $q_f$")
a1.plot(tr["t"], tr["q2"], label="$q_2$")
a1.set_ylabel(f"joint 2 ({units['q2']})")
a1.legend()
a2.plot(tr["t"], tr["q1"], label="$q_1$")
a2.set_ylabel(f"joint 1 ({units['q1']})")
a2.set_xlabel("time (s)")
a1.set_title("Fig 5: the flywheel tracking ramps and a sine (tiptoe from Python)")
fig.tight_layout()
if len(sys.argv) > 1:
    fig.savefig(sys.argv[1], dpi=100)
else:
    plt.show()
