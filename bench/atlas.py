"""The trade's atlas: which method to pick, by pattern, amplitude and on-screen feature size.

    python bench/atlas.py run --out DIR [--python PY] [--views near mid far] [--scenes P:A ...]
    python bench/atlas.py merge DIR [--out DOCS_DIR]

``run`` measures every scene of the atlas -- a pattern (Waves, Scales, Rough) at an amplitude
(0.001, 0.01, 0.05) seen from a camera distance (near, mid, far) -- as its own task: one
``scripts/trade.py --scene P:A --camera-margin M --crop ...`` process per scene, its part in
``DIR/parts/<pattern>_<amplitude>_<view>/``.  A part already there is kept (a stopped run goes on
where it stopped); each task's log is beside its part.  Then it merges.  On a farm the tasks run
in parallel and ``merge`` joins them.

``merge`` reads the parts and writes ``atlas.json`` (every row, each scene's Pareto fronts and
winners), ``atlas.md`` (the tables) and ``atlas.png`` (the matrix of winners) into ``--out``
(default DIR).

The views: the same 1920x1080 frame and camera direction as the trade (``trade.py``), the camera
moved back so that the pot, and every feature on it, spans 1, 1/2 or 1/4 of its near size on
screen (near: the comparison's framing, the pot filling the frame's height).  The crop window
keeps its size in pixels and follows the pot's right silhouette (its centre scaled about the
frame's centre).

A scene's winners: among the rows whose mean ꟻLIP is within the scene's reference noise of the
best row's (the difference between two reference renders of different seeds: smaller differences
are not measured), the one with the least render time, and the one with the least peak memory.
The reference method's own row is the floor, not a contender (it differs from the reference by
samples alone).  The Pareto fronts (ꟻLIP against render time, against memory) are listed beside
them.

Bad arguments: one line and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRADE = os.path.join(REPO, "scripts", "trade.py")

PATTERNS = ("WAVES", "SCALES", "ROUGH")
AMPLITUDES = (0.001, 0.01, 0.05)
NEAR_MARGIN = 1.12  # the trade's (and the comparison's) framing: the pot fills the frame's height
VIEWS = {"near": 1.0, "mid": 2.0, "far": 4.0}  # camera margin over the near framing's
FRAME = (1920, 1080)
# The trade's default window at the near framing (trade.py CROP_FRACTION at 1080p): the body's
# right silhouette against the background and the spout's root.
NEAR_CROP = (1152, 389, 256, 144)
# The window rendered per view, about that centre.  The far view has the trade's 256x144; the
# near and mid views 160x90, for time: their tasks dice and trace more (on the 2 shared cores, at
# load 7-8, a far task took 67-138 s at 256x144).
WINDOW = {"near": (160, 90), "mid": (160, 90), "far": (256, 144)}
# The reference twin's segments per view: its triangles keep one size on screen in every view
# (256 segments at the near framing, as in the quick trade).
REFERENCE_TWIN = {"near": 256, "mid": 128, "far": 64}
# The rows that answer "which to pick": the Bump node, both analytic bumps, the adaptive twin,
# Cycles' Displacement and Bump, and the reference twin itself (its row is the noise floor).
METHODS = ("bump_node", "analytic_first_order", "analytic_exact", "twin_adaptive", "cycles_displacement_bump_1px")
# What every task measures besides (trade.py flags), sized for 2 shared cores: 16 samples, one
# timed render after the warm-up, the references at 64 samples; no EEVEE (its first render of
# each material takes tens of seconds on the CPU here), no shading-cost table.
TRADE_OPTIONS = ("--samples", "16", "--reference-samples", "64", "--repeat", "1", "--no-eevee", "--shading-patterns")
PART_FILE = "trade_part.json"


class UsageError(Exception):
    """Bad input: one line, exit status 2."""


# ---------------------------------------------------------------- the scenes


def view_crop(view: str, frame=FRAME, near_crop=NEAR_CROP) -> tuple[int, int, int, int]:
    """The crop window (x, y, w, h from the top-left) of ``view``: the view's WINDOW, its centre
    the near window's scaled about the frame's centre by 1 / the view's margin factor (the pot
    shrinks about the frame's centre, where the camera aims), kept inside the frame."""
    k = VIEWS[view]
    fw, fh = frame
    x, y, nw, nh = near_crop
    w, h = WINDOW[view]
    cx = fw / 2 + (x + nw / 2 - fw / 2) / k
    cy = fh / 2 + (y + nh / 2 - fh / 2) / k
    nx = min(max(round(cx - w / 2), 0), fw - w)
    ny = min(max(round(cy - h / 2), 0), fh - h)
    return nx, ny, w, h


def task_methods(view: str) -> tuple[str, ...]:
    """trade.py's --resolutions and --methods of a view's tasks."""
    n = REFERENCE_TWIN[view]
    return ("--resolutions", str(n), "--methods", *METHODS, f"twin_uniform_{n}_analytic")


def part_name(pattern: str, amplitude: float, view: str) -> str:
    return f"{pattern.lower()}_{amplitude:g}_{view}"


def atlas_scenes(patterns=PATTERNS, amplitudes=AMPLITUDES, views=tuple(VIEWS)):
    """(pattern, amplitude, view) of every scene, the cheapest views first (far, then mid, then
    near): a run stopped early has whole views of every pattern rather than none."""
    order = sorted(views, key=lambda v: -VIEWS[v])
    return [(p, a, v) for v in order for p in patterns for a in amplitudes]


# ---------------------------------------------------------------- winners


def _pareto_front(cost, error):
    return _trade_measures().pareto_front(cost, error)


def _trade_measures():
    """bench/trade_measures.py beside this file (numpy only), without Blender."""
    name = "_bench_trade_measures"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, os.path.join(REPO, "bench", "trade_measures.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def scene_verdict(rows: list[dict], noise: float, reference: str | None = None) -> dict:
    """Winners and Pareto fronts of one scene's rows (each with ``method``, ``flip``,
    ``render_s``, ``peak_mib``).  ``noise``: the scene's reference noise (mean ꟻLIP of one
    reference against the other); rows within it of the best ꟻLIP are equally good.
    ``reference``: the reference's method, left out (its row differs from the reference by
    samples alone: the floor, not a contender).  {best, tied, time_winner, memory_winner,
    time_front, memory_front} (method ids; the fronts by increasing cost)."""
    rows = [r for r in rows if _finite(r.get("flip")) and r["method"] != reference]
    if not rows:
        return {"best": None, "tied": [], "time_winner": None, "memory_winner": None,
                "time_front": [], "memory_front": []}
    best = min(rows, key=lambda r: r["flip"])
    tied = [r for r in rows if r["flip"] <= best["flip"] + noise]

    def cheapest(key):
        costed = [r for r in tied if _finite(r.get(key))]
        return min(costed, key=lambda r: (r[key], r["flip"]))["method"] if costed else None

    def front(key):
        cost = [r[key] if _finite(r.get(key)) else math.nan for r in rows]
        return [rows[i]["method"] for i in _pareto_front(cost, [r["flip"] for r in rows])]

    return {"best": best["method"], "tied": [r["method"] for r in tied], "time_winner": cheapest("render_s"),
            "memory_winner": cheapest("peak_mib"), "time_front": front("render_s"), "memory_front": front("peak_mib")}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


# ---------------------------------------------------------------- run


def run(out_dir: str, python: str, scenes, extra=()) -> int:
    """Every scene's task in turn (those whose part exists are kept), then the merge."""
    parts = os.path.join(out_dir, "parts")
    os.makedirs(parts, exist_ok=True)
    t0 = time.perf_counter()
    failed = []
    for k, (pattern, amplitude, view) in enumerate(scenes, 1):
        folder = os.path.join(parts, part_name(pattern, amplitude, view))
        if os.path.isfile(os.path.join(folder, PART_FILE)):
            print(f"[{k}/{len(scenes)}] {part_name(pattern, amplitude, view)}: measured already, kept", flush=True)
            continue
        os.makedirs(folder, exist_ok=True)
        margin = NEAR_MARGIN * VIEWS[view]
        cmd = [python, TRADE, "--out", folder, "--scene", f"{pattern}:{amplitude:g}",
               "--scenes", f"{pattern}:{amplitude:g}", "--camera-margin", f"{margin:g}",
               "--crop", *map(str, view_crop(view)), *task_methods(view), *TRADE_OPTIONS, *extra]
        start = time.perf_counter()
        print(f"[{k}/{len(scenes)}] {_mmss(start - t0)} · {part_name(pattern, amplitude, view)} ...", flush=True)
        with open(os.path.join(folder, "task.log"), "w") as log:
            log.write(" ".join(cmd) + "\n")
            log.flush()
            status = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
        took = time.perf_counter() - start
        if status != 0:
            failed.append(part_name(pattern, amplitude, view))
            print(f"    failed (exit {status}) after {took:.0f} s: see {folder}/task.log", flush=True)
        else:
            print(f"    done in {took:.0f} s", flush=True)
    print(f"all tasks in {_mmss(time.perf_counter() - t0)}; {len(failed)} failed"
          + (f": {', '.join(failed)}" if failed else ""), flush=True)
    merge(out_dir, out_dir)
    return 1 if failed else 0


def _mmss(seconds: float) -> str:
    return f"{int(seconds // 60):02d}:{int(seconds % 60):02d}"


# ---------------------------------------------------------------- merge


def read_parts(parts_dir: str) -> list[dict]:
    """Every part under ``parts_dir`` ({name, view, part: the trade's part JSON}), in atlas order."""
    found = {}
    for name in sorted(os.listdir(parts_dir)) if os.path.isdir(parts_dir) else []:
        path = os.path.join(parts_dir, name, PART_FILE)
        if not os.path.isfile(path):
            continue
        view = name.rsplit("_", 1)[-1]
        if view not in VIEWS:
            continue
        with open(path) as fh:
            found[name] = {"name": name, "view": view, "part": json.load(fh)}
    order = {part_name(p, a, v): i for i, (p, a, v) in enumerate(atlas_scenes())}
    return sorted(found.values(), key=lambda e: order.get(e["name"], len(order)))


def merge(in_dir: str, out_dir: str) -> dict:
    parts = read_parts(os.path.join(in_dir, "parts"))
    if not parts:
        raise UsageError(f"no parts in {os.path.join(in_dir, 'parts')}: run 'atlas.py run' first")
    os.makedirs(out_dir, exist_ok=True)
    scenes = []
    for entry in parts:
        part = entry["part"]
        sc = part["scenes"][0]
        rows = [r for r in part["rows"] if r.get("engine", "CYCLES") == "CYCLES"]
        noise = (sc.get("flip_reference_noise") or {}).get("flip") or 0.0
        # the reference method's own row: its image differs from the reference by samples alone
        floor = next((r["flip"] for r in rows if r["method"] == sc.get("flip_reference")), None)
        scenes.append({"name": entry["name"], "pattern": sc["pattern"], "amplitude": sc["amplitude"],
                       "view": entry["view"], "camera_margin": part.get("camera_margin"), "crop": part.get("crop"),
                       "frame": part.get("frame"), "reference_noise": noise, "floor": floor, "duration_s": part.get("duration_s"),
                       "flip_reference": sc.get("flip_reference"), "rows": rows,
                       **scene_verdict(rows, noise, sc.get("flip_reference"))})
    first = parts[0]["part"]
    result = {"blender": first.get("blender"), "machine": first.get("machine"), "image": first.get("image"),
              "repeat": first.get("repeat"), "flip": first.get("flip"),
              "duration_s": sum(s["duration_s"] or 0 for s in scenes), "scenes": scenes,
              "missing": [part_name(p, a, v) for p, a, v in atlas_scenes()
                          if part_name(p, a, v) not in {s["name"] for s in scenes}]}
    with open(os.path.join(out_dir, "atlas.json"), "w") as fh:
        json.dump(result, fh, indent=1)
    with open(os.path.join(out_dir, "atlas.md"), "w") as fh:
        fh.write(markdown(result))
    picture(os.path.join(out_dir, "atlas.png"), result)
    print(f"atlas of {len(scenes)} scenes ({len(result['missing'])} missing) in {out_dir}: atlas.json, atlas.md, "
          "atlas.png", flush=True)
    return result


def _f(x, fmt):
    return "—" if not _finite(x) else format(x, fmt)


def markdown(result) -> str:
    img = result.get("image") or {}
    lines = ["# The trade's atlas", "",
             f"Blender {result['blender']}, Cycles CPU, {img.get('samples')} samples, the "
             f"{img.get('width')}×{img.get('height')} frame with a crop window per view; one timed render after a "
             f"warm-up (repeat {result['repeat']}); {result['machine']}. Tasks' time together: "
             f"{result['duration_s'] / 60:.1f} min. Made by `python bench/atlas.py run` (see its docstring).", "",
             "Winner (time): the fastest row whose mean ꟻLIP is within the scene's reference noise of the best; "
             "winner (memory): the same with the least peak memory. Fronts: the Pareto fronts of mean ꟻLIP against "
             "render time and against peak memory, by increasing cost; the reference method's row (the floor) "
             "is not a contender. noise: one 64-sample reference against "
             "another (seed 1 against 0); floor: the reference method's own row (its 16-sample render against the "
             "reference: sampling alone). The noise below the floor and below the spread between the rows is what "
             "makes the ranking a measurement.", ""]
    if result["missing"]:
        lines += [f"**Not measured** ({len(result['missing'])} of {len(atlas_scenes())} scenes): "
                  + ", ".join(result["missing"]) + ".", ""]
    lines += ["| scene | view | best ꟻLIP | noise | floor | spread | winner (time) | winner (memory) | "
              "front: ꟻLIP vs time | front: ꟻLIP vs memory |", "|---|---|---|---|---|---|---|---|---|---|"]
    for s in result["scenes"]:
        by = {r["method"]: r for r in s["rows"]}
        best = by.get(s["best"], {})
        flips = [r["flip"] for r in s["rows"] if _finite(r.get("flip"))]
        spread = max(flips) - min(flips) if flips else None
        lines.append(f"| {s['pattern'].title()} {s['amplitude']:g} | {s['view']} | {s['best']} "
                     f"{_f(best.get('flip'), '.4f')} | {s['reference_noise']:.4f} | {_f(s['floor'], '.4f')} | "
                     f"{_f(spread, '.4f')} | {s['time_winner']} | "
                     f"{s['memory_winner']} | {' → '.join(s['time_front'])} | {' → '.join(s['memory_front'])} |")
    for s in result["scenes"]:
        lines += ["", f"## {s['pattern'].title()} {s['amplitude']:g}, {s['view']} (camera margin "
                  f"{_f(s['camera_margin'], '.2f')}, crop {s['crop']})", "",
                  "| method | render s | peak MiB | triangles | p95° | silhouette px | ꟻLIP | ꟻLIP p95 | |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in s["rows"]:
            marks = [m for m, on in (("time winner", r["method"] == s["time_winner"]),
                                     ("memory winner", r["method"] == s["memory_winner"]),
                                     ("time front", r["method"] in s["time_front"]),
                                     ("memory front", r["method"] in s["memory_front"])) if on]
            tri = r.get("triangles")
            lines.append(f"| {r['method']} | {_f(r.get('render_s'), '.2f')} | {_f(r.get('peak_mib'), '.0f')} | "
                         f"{_f(tri, ',')}{' (rule)' if r['method'].startswith('cycles_') else ''} | "
                         f"{_f((r.get('angle_deg') or {}).get('p95'), '.2f')} | {_f(r.get('silhouette_px'), ',')} | "
                         f"{_f(r.get('flip'), '.4f')} | {_f(r.get('flip_p95'), '.3f')} | {', '.join(marks)} |")
    return "\n".join(lines) + "\n"


def picture(path, result) -> None:
    """The matrix of winners: a row per pattern and amplitude, a column per view; one panel for
    time, one for memory; each cell the winner's name, coloured by method, and its ꟻLIP."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    scenes = {(s["pattern"], s["amplitude"], s["view"]): s for s in result["scenes"]}
    rows = [(p, a) for p in PATTERNS for a in AMPLITUDES]
    views = list(VIEWS)
    winners = sorted({s[k] for s in result["scenes"] for k in ("time_winner", "memory_winner") if s[k]})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # one colour per method whatever the winners (pictures of two runs read alike)
    known = list(METHODS) + [m for m in winners if m not in METHODS]
    colour = {m: colours[i % len(colours)] for i, m in enumerate(known)}
    fig, axes = plt.subplots(1, 2, figsize=(13, 7.5))
    for ax, key, title in ((axes[0], "time_winner", "least render time"), (axes[1], "memory_winner", "least memory")):
        for i, (p, a) in enumerate(rows):
            for j, v in enumerate(views):
                s = scenes.get((p, a, v))
                winner = s[key] if s else None
                ax.add_patch(plt.Rectangle((j, i), 1, 1, color=colour.get(winner, "#dddddd"), alpha=0.55))
                if s is None:
                    text = "not measured"
                else:
                    r = next((r for r in s["rows"] if r["method"] == winner), {})
                    text = f"{(winner or '—').replace('_', ' ')}\nꟻLIP {_f(r.get('flip'), '.3f')}"
                ax.text(j + 0.5, i + 0.5, text, ha="center", va="center", fontsize=7)
        ax.set_xlim(0, len(views))
        ax.set_ylim(len(rows), 0)
        ax.set_xticks([j + 0.5 for j in range(len(views))], [f"{v} (×{1 / VIEWS[v]:g} size)" for v in views])
        ax.set_yticks([i + 0.5 for i in range(len(rows))], [f"{p.title()} {a:g}" for p, a in rows])
        ax.set_title(f"{title}, ꟻLIP within the reference noise of the best", fontsize=9)
    fig.legend(handles=[Patch(color=colour[m], alpha=0.55, label=m) for m in winners], loc="lower center",
               ncol=min(len(winners), 4), fontsize=8)
    fig.suptitle("The trade's atlas: which method to pick (Cycles, 1920×1080 frame)", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ---------------------------------------------------------------- command line


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: error: {message}")


def _scene(text: str):
    pattern, sep, amp = text.partition(":")
    if not sep or pattern.upper() not in PATTERNS:
        raise argparse.ArgumentTypeError(f"expected PATTERN:AMPLITUDE with one of {', '.join(PATTERNS)}, got {text!r}")
    try:
        value = float(amp)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {amp!r}") from None
    if value not in AMPLITUDES:
        raise argparse.ArgumentTypeError(f"the atlas's amplitudes are {', '.join(f'{a:g}' for a in AMPLITUDES)}")
    return pattern.upper(), value


def parser():
    p = _Parser(prog="atlas.py", description="The trade's atlas: winners by pattern, amplitude and feature size.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="measure every scene (one trade.py task each), then merge")
    r.add_argument("--out", required=True)
    r.add_argument("--python", default=sys.executable, help="the Python with bpy (or Blender's command) for trade.py")
    r.add_argument("--views", nargs="+", choices=tuple(VIEWS), default=list(VIEWS))
    r.add_argument("--scenes", nargs="+", type=_scene, default=None, metavar="PATTERN:AMP")
    m = sub.add_parser("merge", help="join the parts into atlas.json, atlas.md, atlas.png")
    m.add_argument("dir")
    m.add_argument("--out", default=None)
    for q in (r, m):
        q.error = p.error
    return p


def main(argv=None) -> int:
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.command == "merge":
        merge(args.dir, args.out or args.dir)
        return 0
    pairs = args.scenes or [(pt, a) for pt in PATTERNS for a in AMPLITUDES]
    scenes = [s for s in atlas_scenes(views=args.views) if (s[0], s[1]) in pairs]
    return run(os.path.abspath(args.out), args.python, scenes)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UsageError as exc:
        sys.stderr.write(f"{exc}\n")
        sys.exit(2)
