"""How sure is a located point? First-order ground ellipses beside a Monte Carlo, by grazing angle.

    python examples/ground_ellipses.py [OUT.png]

The default rig 40 m up, its camera pitched 25 deg below the level, with the errors of a small
drone's EKF, encoders and calibration (attitude 0.3 deg roll and pitch, 1.5 deg heading,
position 1 m horizontally and 2 m vertically, gimbal 0.5 deg (its encoders and its
stabilization: the stabilizer cancels the body's roll and pitch, so these dominate), focal
lengths 5 px, the pixel 1 px). Pixels from the image's bottom edge up towards the horizon see
the ground ever more obliquely: the first-order 95 % ellipse of each
(``gimbalpin.uncertainty.locate_uncertainty``) is printed and compared with 20,000 samples
through the batch path (``monte_carlo_locate``, ``compare``); first order holds at steep rays
and breaks down as the ray grazes the ground, where first order's own flag
(``first_order_trusted``) says so too. With a path it draws them (the README's figure,
docs/img/uncertainty.png): the samples, the first-order 95 % ellipses, each labelled by its
grazing angle.
"""

import sys

import numpy as np

import gimbalpin as gp
from gimbalpin.uncertainty import InputErrors, compare, locate_uncertainty, monte_carlo_locate

rig = gp.Rig.default()
k = rig.intrinsics
state = gp.State.from_rpy([0.0, 0.0, 40.0], [0.0, 0.0, np.pi / 2], gimbal_pitch=np.radians(25))
errors = InputErrors.from_std(attitude=np.radians([0.3, 0.3, 1.5]), position=[1.0, 1.0, 2.0],
                              gimbal=np.radians(0.5), intrinsics=[5.0, 5.0, 0.0, 0.0],
                              pixel=1.0)
rows = [k.height - 1.0, 700.0, 400.0, 250.0, 160.0, 120.0, 100.0]
results = []
for v in rows:
    g = locate_uncertainty(rig, state, (k.cx, v), 0.0, errors)
    s = monte_carlo_locate(rig, state, (k.cx, v), 0.0, errors, 20_000, seed=1)
    a = compare(g.point, s, dims=2)
    results.append((v, g, s, a))
    e = g.ellipse
    print(f"pixel row {v:6.1f}: grazing {np.degrees(g.located.grazing_angle):5.1f} deg, range "
          f"{g.located.range:6.1f} m, 95 % ellipse {e.scale() * e.semi_major:6.2f} x "
          f"{e.scale() * e.semi_minor:5.2f} m; first order "
          f"{'trusted' if g.first_order_trusted else 'doubtful'}; {a.message}")
agree = sum(a.agrees for *_, a in results)
print(f"ground ellipses: first order agrees at {agree} of {len(results)} pixels")

if len(sys.argv) > 1:
    from gimbalpin.errors import InvalidInputError
    from gimbalpin.plotting import plot_format, pyplot, save

    try:
        fmt = plot_format(sys.argv[1])
    except InvalidInputError:  # a name without a known format: PNG
        fmt = "png"
    plt = pyplot("the ground ellipses figure")
    fig, axes = plt.subplots(2, 4, figsize=(13, 6.8))
    for ax, (v, g, s, a) in zip(axes.flat, results, strict=False):
        c = g.point.value[:2]
        pts = s.kept[:6000, :2] - c
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=1.0, alpha=0.3,
                color="tab:blue" if a.agrees else "tab:red")
        ring = g.ellipse.polygon(0.95, 120) - c
        ax.plot(ring[:, 0], ring[:, 1], "k-", lw=1.2)
        half = 1.6 * g.ellipse.scale() * g.ellipse.semi_major
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_title(f"row {v:.0f}: {np.degrees(g.located.grazing_angle):.1f} deg, "
                     f"{g.located.range:.0f} m away", fontsize=9)
        ax.text(0.03, 0.03, f"covariances {100 * a.relative_difference:.2g} % apart\n"
                f"{100 * a.coverage:.1f} % inside", transform=ax.transAxes, fontsize=7.5)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    last = axes.flat[-1]
    last.axis("off")
    last.plot([], [], "k-", label="first order: 95 % ellipse")
    last.plot([], [], "o", color="tab:blue", label="samples: first order agrees")
    last.plot([], [], "o", color="tab:red", label="samples: first order broken down")
    last.legend(loc="center", fontsize=9)
    fig.suptitle("Where the centre column of the image sees the ground, 40 m up, camera 25 deg "
                 "down: east, north about each point [m]", fontsize=11)
    fig.tight_layout()
    print(f"wrote {save(fig, sys.argv[1], fmt=fmt)}")
