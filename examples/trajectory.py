"""A notebook-style example: plan the quintic and the cubic move the command line plans, check
the quintic's ends, and plot both with matplotlib (written to trajectory.png).

    pip install matplotlib && python examples/trajectory.py
"""

# %% Plan the two moves between the same poses, each as fast as the joints' limits allow.
import matplotlib

matplotlib.use("Agg")  # no display needed: the figure goes to a file
import matplotlib.pyplot as plt
import numpy as np

import hephaestus

start, end = [0.0, 0.0, 0.0], [45.0, 30.0, -20.0]
quintic = hephaestus.trajectory(start, end, kind="quintic", samples=200)
cubic = hephaestus.trajectory(start, end, kind="cubic", samples=200)
print(f"quintic {quintic['duration_s']:.2f} s, cubic {cubic['duration_s']:.2f} s")

# %% A quintic starts and ends at rest with no acceleration; a cubic only at rest.
assert np.allclose(quintic["q_deg"][[0, -1]], [start, end])
assert np.allclose(quintic["qd_deg_s"][[0, -1]], 0, atol=1e-9)
assert np.allclose(quintic["qdd_deg_s2"][[0, -1]], 0, atol=1e-9)

# %% Where the tool goes along the quintic: forward kinematics of every sample, in one batch.
tool = hephaestus.ArmModel().fk(quintic["q_deg"])

# %% Plot: each joint's angle, speed and acceleration against time, and the tool path.
fig, axes = plt.subplots(2, 2, figsize=(11, 8))
for traj, style in ((quintic, "-"), (cubic, "--")):
    for j in range(3):
        label = f"q{j + 1} {traj['kind']}"
        axes[0, 0].plot(traj["t"], traj["q_deg"][:, j], style, label=label)
        axes[0, 1].plot(traj["t"], traj["qd_deg_s"][:, j], style, label=label)
        axes[1, 0].plot(traj["t"], traj["qdd_deg_s2"][:, j], style, label=label)
for ax, what in zip(axes.flat, ("angle (°)", "speed (°/s)", "acceleration (°/s²)")):
    ax.set(xlabel="t (s)", ylabel=what)
    ax.grid(True)
axes[0, 0].legend(fontsize=8)
axes[1, 1].plot(np.hypot(tool[:, 0], tool[:, 1]), tool[:, 2])
axes[1, 1].set(xlabel="reach from the base axis (mm)", ylabel="height z (mm)", title="tool path, quintic")
axes[1, 1].axis("equal")
fig.tight_layout()
fig.savefig("trajectory.png", dpi=100)
print("wrote trajectory.png")
