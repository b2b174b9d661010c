"""Figures of a run (matplotlib, PNG), after the paper's Figs. 5-10, plus force and margins."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _equal_axes_3d(ax, points: np.ndarray, min_span: float = 0.1) -> None:
    """One scale on the three axes, at least ``min_span`` [m] wide: matplotlib's autoscale would
    stretch an axis the path barely moves along (1e-5 m) until a straight path looks zig-zag."""
    pts = points[np.all(np.isfinite(points), axis=1)]
    if not len(pts):
        return
    centre = 0.5 * (pts.min(0) + pts.max(0))
    half = 0.5 * max(float(np.ptp(pts, axis=0).max()), min_span)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)


def write_figures(session, summary: dict, out_dir: str | Path) -> list[Path]:
    """Write every figure the run has data for; returns the files."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    a = session.log.arrays()
    t = a["t"]
    files: list[Path] = []

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    # Fig. 5: QP execution time
    qp = a["qp_time_us"][np.isfinite(a["qp_time_us"])]
    if qp.size:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        ax.hist(qp, bins=60, color="tab:blue")
        ax.axvline(np.mean(qp), color="k", ls="--", label=f"mean {np.mean(qp):.0f} µs")
        ax.axvline(np.max(qp), color="r", ls=":", label=f"max {np.max(qp):.0f} µs")
        ax.set_xlabel("stage-1 QP solve time [µs]")
        ax.set_ylabel("cycles")
        ax.set_title(f"QP execution time ({summary['qp_size']['variables']} variables × "
                     f"{summary['qp_size']['constraints']} constraints)")
        ax.legend()
        save(fig, "fig5_qp_time.png")

    # Fig. 6/8: bird's-eye view of TCP (blue) and elbow (green) paths with the walls, and the side view
    save(paths_figure(plt, a, session.walls_seen), "fig6_birdseye.png")

    # the scene from above and from the side: the objects' paths, the obstacles, the table
    if session.scenario.scene_objects or session.scenario.obstacles:
        save(scene_figure(plt, a, session.scenario), "scene.png")

    # Fig. 7/9: the object in the image (a robot without a camera has none)
    if session.cam is not None:
        save(image_figure(plt, a, session.cam, session.scenario.ball_radius), "fig7_image.png")

    # Fig. 10: 3-D TCP trajectory with the planned trajectories
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for _, pts in session.planned:
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "r-", lw=0.6, alpha=0.7)
    ax.plot(a["tcp_pos"][:, 0], a["tcp_pos"][:, 1], a["tcp_pos"][:, 2], "k-", lw=2, label="TCP")
    ax.plot([], [], "r-", label="planned (Ruckig) at sampled cycles")
    _equal_axes_3d(ax, a["tcp_pos"])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    save(fig, "fig10_trajectory3d.png")

    # force: estimated vs true
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for i, c in enumerate("xyz"):
        ax.plot(t, a["f_ext_true"][:, i], "-", lw=1, label=f"true F{c}")
        ax.plot(t, a["f_ext_est"][:, i], "--", lw=1, label=f"estimated F{c}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force at TCP [N]")
    ax.legend(ncol=3, fontsize=7)
    ax.set_title("external force: sensorless estimate vs truth")
    save(fig, "force.png")

    # joints: one curve per joint of the arm (names and limits from the robot's description)
    spec = session.spec
    q = a["q"]
    names = list(spec.joint_names)[: q.shape[1]]
    lim = spec.limits
    fig, (axq, axv) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    for i, name in enumerate(names):
        span = max(float(lim.q_max[i] - lim.q_min[i]), 1e-9)
        axq.plot(t, (q[:, i] - lim.q_min[i]) / span, lw=1, label=name)
        axv.plot(t, a["qd"][:, i] / float(lim.qd_max[i]), lw=1, label=name)
    for ax_, lo in ((axq, 0.0), (axv, -1.0)):
        ax_.axhline(lo, color="k", ls=":", lw=0.8)
        ax_.axhline(1.0, color="k", ls=":", lw=0.8)
    axq.set_ylabel("position in its range")
    axv.set_ylabel("velocity / limit")
    axv.set_xlabel("t [s]")
    axq.legend(ncol=min(len(names), 4), fontsize=7, loc="best")
    axq.set_title(f"{spec.name}: {len(names)} joints (0 and 1: the joint limits)")
    save(fig, "joints.png")

    # margins over time
    save(margins_figure(plt, a, session.walls_seen), "margins.png")
    return files


def releases(active: np.ndarray) -> np.ndarray:
    """The rows where ``\\visibility`` was released: held (``visibility_active`` 1) in the row
    before, not in this one (the constraint lets go near the object, and the image margin then
    goes negative by design, which is no violation)."""
    held = np.asarray(active) == 1
    return np.flatnonzero(held[:-1] & ~held[1:]) + 1


def distinct_walls(walls) -> list:
    """``walls`` with one entry per (axis, side, value, frames): the same ``always`` wall compiled
    again for each REPL input (another span) is one wall to draw."""
    seen: dict[tuple, object] = {}
    for w in walls:
        seen.setdefault((w.axis, w.side, w.value, tuple(w.frames), w.normal), w)
    return list(seen.values())


def paths_figure(plt, a: dict, walls):
    """The TCP's and the elbow's paths seen from above (x-y) and from the side (x-z), with the
    walls, the push (①, ②) and the end (③)."""
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 5.2))
    f = np.linalg.norm(a["f_ext_true"][:, :3], axis=1)
    pushed = np.flatnonzero(f > 0)
    for ax, (i, j), title in zip(axes, ((0, 1), (0, 2)), ("top-down view (x-y)", "side view (x-z)")):
        ax.plot(a["tcp_pos"][:, i], a["tcp_pos"][:, j], "b-", label="TCP")
        ax.plot(a["elbow_pos"][:, i], a["elbow_pos"][:, j], "g-", label="elbow")
        if len(pushed):
            first, last = a["tcp_pos"][pushed[0], [i, j]], a["tcp_pos"][pushed[-1], [i, j]]
            ax.plot(*first, "ko")
            ax.annotate("① push", first, textcoords="offset points", xytext=(6, 6))
            ax.plot(*last, "ks")
            ax.annotate("② release", last, textcoords="offset points", xytext=(6, -12))
        if len(a["tcp_pos"]):
            ax.plot(*a["tcp_pos"][-1, [i, j]], "r*", ms=12, label="③ end")
        axis_names = "xyz"[i], "xyz"[j]
        for w in distinct_walls(walls):
            label = f"wall {w.text} m" if w.normal is None else f"wall {w.text}"
            if w.normal is not None:  # slanted: a line where the view looks along the plane
                n = np.asarray(w.normal)
                if abs(n[3 - i - j]) < 1e-9:  # (3 - i - j: the axis the view looks along)
                    a0 = np.array([n[i], n[j]]) * w.value  # the plane's point nearest the origin
                    ax.axline(tuple(a0), tuple(a0 + [-n[j], n[i]]), color="r", lw=2, label=label)
            elif w.axis == axis_names[1]:
                ax.axhline(w.value, color="r", lw=2, label=label)
            elif w.axis == axis_names[0]:
                ax.axvline(w.value, color="r", lw=2, label=label)
        _finish_view(ax, f"{axis_names[0]} [m]", f"{axis_names[1]} [m]", title)
    return fig


def _outline(plt, ax, shape: str, size, pos, yaw: float, axes: tuple[int, int], **style):
    """Draw an object's or obstacle's outline on ``ax`` in the view of world ``axes`` (0, 1): from
    above, (0, 2): from the side: a circle for a sphere (and a cylinder or capsule from above), a
    rectangle for the rest (a box from above turned by its yaw [rad])."""
    from matplotlib.patches import Circle, Polygon

    i, j = axes
    if shape == "sphere" or (j == 1 and shape in ("cylinder", "capsule")):
        ax.add_patch(Circle((pos[i], pos[j]), size[0], fill=False, **style))
        return
    if shape == "box":
        half = np.array(size, float)
    elif shape == "cylinder":
        half = np.array([size[0], size[0], size[1]])
    else:  # a capsule: its axis along z, its radius round it
        half = np.array([size[0], size[0], size[1] + size[0]])
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half[[i, j]]
    if j == 1 and yaw:
        c, s_ = np.cos(yaw), np.sin(yaw)
        corners = corners @ np.array([[c, s_], [-s_, c]])
    ax.add_patch(Polygon(corners + np.array([pos[i], pos[j]]), closed=True, fill=False, **style))


def scene_figure(plt, a: dict, scenario):
    """The scene from above (x-y) and from the side (x-z): each object's path (the log's true
    ``object_pos``, in its colour, its outline where it started, dashed, and where it ended), the
    obstacles, the table's top (side view) and the TCP's path (grey).

    Args:
        a: the run's log arrays (``object_pos`` (K, n, 3), ``tcp_pos`` (K, 3)).
        scenario: the run's ``sim.scenario.Scenario`` (objects in ``object_pos`` order, obstacles).
    """
    from reactive_lang.sim.scenario import COLORS, table_height

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 5.2))
    objects = scenario.scene_objects
    pos = a["object_pos"]
    for ax, view, title in zip(axes, ((0, 1), (0, 2)), ("scene from above (x-y)", "scene from the side (x-z)")):
        i, j = view
        ax.plot(a["tcp_pos"][:, i], a["tcp_pos"][:, j], "-", color="0.6", lw=1, label="TCP")
        for k, obj in enumerate(objects):
            color = COLORS.get(obj.color, (0.3, 0.3, 0.3))
            path = pos[:, k]
            ax.plot(path[:, i], path[:, j], "-", color=color, lw=2, label=obj.name)
            if len(path):
                _outline(plt, ax, obj.shape, obj.size, path[0], obj.yaw, view, color=color, ls="--", lw=1)
                _outline(plt, ax, obj.shape, obj.size, path[-1], obj.yaw, view, color=color, lw=1.5)
        for ob in scenario.obstacles:
            _outline(plt, ax, ob.shape, ob.size, ob.pos, 0.0, view, color="k", hatch="//", lw=1)
            ax.annotate(ob.name, (ob.pos[i], ob.pos[j]), fontsize=8, ha="center")
        if j == 2:
            ax.axhline(table_height(), color="saddlebrown", lw=2, label="table")
        _finish_view(ax, f"{'xyz'[i]} [m]", f"{'xyz'[j]} [m]", title)
    return fig


def _finish_view(ax, xlabel: str, ylabel: str, title: str) -> None:
    """A view of the scene's axes labelled, to scale, titled, with its legend."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)


def image_figure(plt, a: dict, cam, ball_radius: float):
    """The object's true and measured projections in the camera image, coloured while
    ``\\visibility`` held it, grey where it did not (before it, or after it was released near the
    object: a marker shows each release)."""
    W, H = cam.width, cam.height
    held = a["visibility_active"][:, None] == 1
    fig, ax = plt.subplots(figsize=(6, 4.8))
    true = a["features_true"]
    ax.plot(*np.where(held, true, np.nan).T, "-", color="tab:orange", label="true projection (\\visibility held)")
    ax.plot(*np.where(held, np.nan, true).T, "-", color="0.6", lw=0.8, label="true projection, not held")
    ax.plot(*np.where(held, a["features"], np.nan).T, ".", ms=2, color="tab:blue", label="measured (extrapolated)")
    rel = releases(a["visibility_active"])
    if len(rel):
        ax.plot(*true[rel].T, "kx", ms=9, mew=2, label="\\visibility released")
    ax.add_patch(_rect(plt, 0, 0, W, H, "k", "image border"))
    hidden = cam.view.hidden if cam.view is not None else None
    if hidden is not None and hidden.any():
        ax.imshow(np.ma.masked_where(~hidden, hidden), extent=(0, W, H, 0), cmap="Greys", vmin=0, vmax=1.5,
                  alpha=0.6, interpolation="nearest")
        ax.plot([], [], "s", color="0.5", label="hidden by the fingers")
    (lo_e, lo_f), (hi_e, hi_f) = cam.clear
    m = 5.0 + cam.focal * ball_radius / 0.4
    ax.add_patch(_rect(plt, lo_e + m, lo_f + m, hi_e - lo_e - 2 * m, hi_f - lo_f - 2 * m, "r",
                       "clear view less margin (at 0.4 m)", ls="--"))
    ax.set_xlim(-60, W + 60)
    ax.set_ylim(H + 60, -60)
    ax.set_xlabel("e [px]")
    ax.set_ylabel("f [px]")
    ax.set_title("object position in the camera image")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def margins_figure(plt, a: dict, walls):
    """Each wall's margin over time (one curve per wall and frame) and the true image margin,
    coloured while ``\\visibility`` held it, grey where it did not, with each release marked."""
    t = a["t"]
    fig, ax1 = plt.subplots(figsize=(7, 3.4))
    style = {"tcp": ("b-", "TCP"), "tool": ("m-", "tool"), "elbow": ("g-", "elbow")}
    for w in distinct_walls(walls):
        for frame in w.frames:
            fmt, label = style[frame]
            ax1.plot(t, 1e3 * w.margin(a[f"{frame}_pos"]), fmt, label=f"{label} to wall {w.text}")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("wall margin [mm]")
    ax2 = ax1.twinx()
    margin = np.where(np.isfinite(a["image_margin_true_px"]), a["image_margin_true_px"], np.nan)
    held = a["visibility_active"] == 1
    ax2.plot(t, np.where(held, margin, np.nan), color="tab:orange", label="image margin (true, \\visibility held)")
    ax2.plot(t, np.where(held, np.nan, margin), color="0.6", lw=0.8, label="image margin, not held")
    for k, i in enumerate(releases(a["visibility_active"])):
        ax2.axvline(t[i], color="k", ls="--", lw=0.8, label="\\visibility released" if k == 0 else None)
    ax2.axhline(0, color="tab:orange", ls=":")
    ax2.set_ylabel("image margin [px]")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    ax1.set_title("constraint margins")
    return fig


def _rect(plt, x, y, w, h, color, label, ls="-"):
    return plt.Rectangle((x, y), w, h, fill=False, ec=color, ls=ls, label=label)
