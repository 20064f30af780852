"""Fig. 5: net step Delta x / d0 of an RBC (walled LBM channel) against C1 at A = 4 for two confinements
chi = d0 / 2w (0.38 and 0.5). The paper finds Delta x < 0 at small C1 turning positive at larger C1, with
|Delta x| larger at chi = 0.38. C1 is varied through u1 (Mach number stays below 0.02)."""
from __future__ import annotations

import json
from pathlib import Path

from softprop.experiments.common import save

CAPTION = ("Propulsion step Delta x of a red blood cell in units of d0 against the forward capillary number C1 "
           "(LBM, bounded flow, A = 4) for chi = 0.38 and chi = 0.5.")


def _point(values: dict, cache_dir: Path | None) -> dict:
    from softprop.lbm.run import resolve, simulate_rbc

    import hashlib

    key = json.dumps(values, sort_keys=True)
    name = f"point_{hashlib.sha256(key.encode()).hexdigest()[:16]}.json"
    if cache_dir is not None and (cache_dir / name).exists():
        return json.loads((cache_dir / name).read_text())
    s = simulate_rbc(resolve(values))
    row = {k: s[k] for k in ("C1", "chi", "dx_over_d0", "dx_over_d0_mean", "dx", "v_over_u", "dy_over_d0",
                             "volume_change", "steps", "wall_s")}
    row["u1"] = s["params"]["u1"]
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        (cache_dir / name).write_text(json.dumps(row))
    return row


def run(params: dict | None = None) -> dict:
    from softprop.lbm.run import resolve

    params = dict(params or {})
    quick = params.pop("quick", True)
    cache = params.pop("cache_dir", None)
    cache = Path(cache) if cache else None
    C1s = params.pop("C1", None) or [0.06, 0.12, 0.24, 0.48]
    base = {"preset": "quick" if quick else "paper", "A": 4.0, **params}
    ref = resolve(base)
    series = {}
    # chi = d0 / 2w: 0.38 (the preset's width) and 0.5 (a narrower channel)
    for label, ny in (("0.38", ref.ny), ("0.5", int(round(2 * ref.r0 / 0.5)))):
        pts = []
        for C1 in C1s:
            cfg = resolve({**base, "ny": ny})
            w = 0.5 * ny
            u1 = C1 * w * w / (2 * cfg.r0 * cfg.t_R)
            pts.append(_point({**base, "ny": ny, "u1": u1}, cache))
        series[label] = pts
    return {"figure": "fig5", "caption": CAPTION, "series": series}


def plot(res: dict, out_dir) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    for label, ls in (("0.38", "-"), ("0.5", "--")):
        pts = res["series"].get(label, [])
        ax.plot([p["C1"] for p in pts], [p["dx_over_d0"] for p in pts], ls=ls, marker="o",
                label=rf"$\chi$ = {pts[0]['chi']:.2f}" if pts else label)
    ax.axhline(0, color="gray", lw=0.5)
    ax.set_xlabel(r"$C_1$")
    ax.set_ylabel(r"$\Delta x / d_0$")
    ax.legend(fontsize=8)
    return save(fig, out_dir, "fig5")
