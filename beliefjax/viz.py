"""Plotting for the faces (CLIs, experiments, notebooks). The library core never imports this."""

from __future__ import annotations

import numpy as np


def draw_point2d_map(ax, env, params=None, *, goal_radius: float | None = None) -> None:
    """Draw point2d's workspace, corridors (shaded by noise, hatched by failure rate), start and goal."""
    from matplotlib.patches import Circle, Rectangle

    c = env.config
    (x0, y0), (x1, y1) = c.workspace_low, c.workspace_high
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, color="k"))
    sig = np.array([b.sigma for b in c.corridors])
    for b in c.corridors:
        shade = 0.15 + 0.45 * (b.sigma / sig.max() if sig.max() > 0 else 0)
        ax.add_patch(Rectangle((-c.corridor_half_width, b.y_low), 2 * c.corridor_half_width, b.y_high - b.y_low,
                               color=(0.2, 0.3, 0.8, shade), lw=0, hatch="//" if b.p_success < 0.99 else None,
                               fill=True))
        ax.text(0, 0.5 * (b.y_low + b.y_high), f"sigma {b.sigma:g}, p_s {b.p_success:g}", ha="center",
                va="center", fontsize=7, color="k", alpha=0.8)
    ax.plot(*c.start_mean, "go", ms=2.5, label="start")
    r = c.goal_radius if goal_radius is None else goal_radius
    ax.add_patch(Circle(c.goal_center, r, fill=False, color="m", lw=2, label="goal"))
    ax.set_xlim(x0 - 0.05, x1 + 0.05)
    ax.set_ylim(y0 - 0.05, y1 + 0.05)
    ax.set_aspect("equal")


def plot_point2d_dataset(batch, env, path, *, max_points: int = 60_000, seed: int = 0) -> None:
    """Scatter a sample of a point2d dataset's states, coloured by failure, over the corridor map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    n = len(batch.x)
    idx = rng.choice(n, size=min(n, max_points), replace=False)
    x, failed = np.asarray(batch.x)[idx], np.asarray(batch.failed)[idx]
    fig, ax = plt.subplots(figsize=(7, 6.2))
    ax.scatter(*x[~failed].T, s=0.3, c="0.45", alpha=0.5, label="valid transition")
    ax.scatter(*x[failed].T, s=3, c="r", alpha=0.8, label="failed transition")
    draw_point2d_map(ax, env)
    ax.set_title(f"{env.name}: {len(idx):,} of {n:,} transitions (start states), failures in red")
    ax.legend(loc="upper left", fontsize=7, markerscale=3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
