"""``softprop run rbc``: one red blood cell in the walled lattice-Boltzmann channel (lattice units).

Paper preset (parameter list): r0 = 9, 2w = 47, Sx = Sz = 128, tau = 1, kS = 6.51879e-4, kalpha = 6.51879e-2,
kB = 2.08293e-4, kV = 6.51879e-2, u1 = 1.6e-3, A = 4 (u2 = -4e-4), T1 = 2e5, 3 periods (chi = 0.38). It needs a
GPU to finish in reasonable time (3e6 steps of 770k nodes); the ``quick`` preset halves every length
(r0 = 4.5, 2w = 24, Sx = Sz = 48) at the same C1 and chi and T1 = 10 t_R (11600 steps; t_R = 1150.6), and runs on one core in ~6 min.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path


from softprop.analysis.observables import capillary_number, net_steps_minima, net_steps_stroboscopic
from softprop.config import P, Validated
from softprop.errors import ParameterError
from softprop.io import checkpoint as ckpt_io

ENGINE = "lbm"
#: lattice speed of sound (D3Q19) and the largest Mach number a run accepts
CS = 1.0 / math.sqrt(3.0)
MACH_MAX = 0.1


@dataclass(frozen=True)
class RbcLbmConfig(Validated):
    Sx: int = P(128, "dx", "periodic box length along the flow", lo=8, lo_open=False)
    ny: int = P(47, "dx", "fluid nodes across the channel (2w)", lo=4, lo_open=False)
    Sz: int = P(128, "dx", "periodic box width", lo=8, lo_open=False)
    tau: float = P(1.0, "dt", "BGK relaxation time", lo=0.5)
    r0: float = P(9.0, "dx", "RBC large radius (d0 = 2 r0)", lo=0)
    kS: float = P(6.51879e-4, "lattice", "Skalak strain modulus", lo=0)
    kalpha: float = P(6.51879e-2, "lattice", "Skalak area-dilation modulus", lo=0)
    kB: float = P(2.08293e-4, "lattice", "Helfrich bending modulus", lo=0, lo_open=False)
    kV: float = P(6.51879e-2, "lattice", "volume modulus", lo=0, lo_open=False)
    subdivisions: int = P(3, "1", "icosphere subdivisions of the mesh (3: 642 nodes)", lo=0, lo_open=False, hi=4,
                          hi_open=False)
    u1: float = P(1.6e-3, "dx/dt", "forward centre-line velocity amplitude")
    A: float = P(4.0, "1", "asymmetry T2/T1 = -u1/u2", lo=0)
    T1: int = P(200000, "dt", "forward section length (steps)", lo=1, lo_open=False)
    periods: int = P(3, "1", "flow periods", lo=1, lo_open=False)
    kernel: str = P("peskin4", "-", "immersed-boundary kernel", choices=("peskin4", "roma3", "hat2"))
    drive: str = P("force", "-", "driving of u~(t)", choices=("force", "pi"))
    backend: str = P("cpu", "-", "cpu, or gpu (needs cupy and a CUDA GPU)", choices=("cpu", "gpu"))
    samples_per_period: int = P(400, "1", "centre samples per period", lo=2, lo_open=False, hi=100_000,
                                hi_open=False)
    snapshot_every: int = P(40, "1", "bead positions stored every this many samples", lo=1, lo_open=False)
    fast_forward: float = P(0.0, "1", "phase fast-forward error budget per section in d0 (0 = off)", lo=0,
                            lo_open=False, hi=1)

    def __post_init__(self):
        super().__post_init__()
        if self.u1 == 0:
            raise ParameterError("u1", "must be non-zero")
        # the runtime stop is Mach > 0.1 anywhere; the centre-line velocity u1 alone must stay below it
        if abs(self.u1) >= MACH_MAX * CS:
            raise ParameterError("u1", f"must be below Mach {MACH_MAX} in magnitude, |u1| < {MACH_MAX * CS:.4g} "
                                       f"(lattice units), got {self.u1!r}")
        if self.r0 * 2 >= self.ny:
            raise ParameterError("r0", f"must be below ny/2 = {self.ny / 2} (the cell must fit the channel)")
        T2 = self.A * self.T1
        if abs(T2 - round(T2)) > 1e-9:
            raise ParameterError("A", f"A * T1 must be an integer number of steps, got {T2}")

    @property
    def eta(self) -> float:
        return (self.tau - 0.5) / 3.0

    @property
    def t_R(self) -> float:
        return self.eta * self.r0 / self.kS


PRESETS = {
    "paper": {},
    "quick": dict(Sx=48, ny=24, Sz=48, r0=4.5, subdivisions=2, T1=11600, snapshot_every=40),
    "chi05": dict(ny=36),
}


def resolve(values: dict) -> RbcLbmConfig:
    from softprop.config import coerce

    values = dict(values)
    preset = values.pop("preset", "paper")
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ParameterError("preset", f"must be one of {', '.join(PRESETS)}, got {preset!r}")
    merged = {**PRESETS[preset], **values}
    types = {f.name: f.type for f in dataclasses.fields(RbcLbmConfig)}
    kw = {}
    for k, v in merged.items():
        if k not in types:
            raise ParameterError(k or "''", "unknown parameter for model 'rbc'; valid keys: preset, " + ", ".join(sorted(types)))
        kw[k] = coerce(k, v, types[k])
    return RbcLbmConfig(**kw)


def simulate_rbc(cfg: RbcLbmConfig, out_dir=None, progress=None, restart: bool = False) -> dict:
    """Run one RBC in the walled channel; the summary dict (``softprop run rbc --json``).

    With ``out_dir`` the run checkpoints after every period (fluid PDFs, velocity field, cell, detector and
    drive state) and a rerun resumes from it bit for bit; ``restart`` discards the folder's checkpoint.
    """
    from softprop.flows.waveforms import RectangularPulse
    from softprop.hydro.stokesian import DriverOptions, RunState
    from softprop.lbm.channel import Channel, ChannelConfig
    from softprop.lbm.coupled import Drive, run_lbm
    from softprop.lbm.ibm import ImmersedBoundary
    from softprop.particles.rbc import red_blood_cell

    if cfg.backend == "gpu":
        try:
            import cupy  # noqa: F401
        except ImportError:
            raise ParameterError("backend", "gpu needs cupy and a CUDA GPU; this machine has none (use cpu)") from None
        raise ParameterError("backend", "the GPU lattice kernels are not wired in yet; use backend=cpu")
    ch = Channel(ChannelConfig(Sx=cfg.Sx, ny=cfg.ny, Sz=cfg.Sz, tau=cfg.tau))
    particle = red_blood_cell(r0=cfg.r0, a=0.5, kS=cfg.kS, kalpha=cfg.kalpha, kB=cfg.kB, kV=cfg.kV,
                              subdivisions=cfg.subdivisions)
    wf = RectangularPulse(cfg.u1, cfg.A, float(cfg.T1))
    opts = DriverOptions(samples_per_period=cfg.samples_per_period, snapshot_every=cfg.snapshot_every,
                         check_every=50, fast_forward=cfg.fast_forward)
    ib = ImmersedBoundary(cfg.ny, cfg.kernel)
    out = Path(out_dir) if out_dir is not None else None
    flat = dataclasses.asdict(cfg)
    h = ckpt_io.config_hash(flat)
    src, vel = ch.dh.cpu_arrays["src"], ch.dh.cpu_arrays["u"]
    state = None
    ck = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        ck = out / "checkpoint_lbm.npz"

        def parse(a) -> RunState:
            st = RunState.from_arrays(a)
            if a["pdfs"].shape != src.shape or a["velocity"].shape != vel.shape or st.x.shape != (3, particle.n_beads):
                raise ValueError(f"lattice {a['pdfs'].shape} / cell {st.x.shape} do not match this run")
            src[...] = a["pdfs"]
            # the PI drive reads the previous step's velocity field: part of the state
            vel[...] = a["velocity"]
            ch.time = int(st.t)
            return st

        state = ckpt_io.load(ck, config_hash=h, engine=ENGINE, restart=restart, parse=parse)

    def on_period(s):
        if ck is not None:
            ckpt_io.save(ck, {"pdfs": src, "velocity": vel, **s.to_arrays()}, config_hash=h, engine=ENGINE)

    def on_blowup(s):
        return ckpt_io.save_last_good(out, "last_good_state_lbm.npz", s.to_arrays(), config_hash=h, engine=ENGINE)

    v0 = particle.terms[2].V0
    st = run_lbm(particle, ch, wf, cfg.periods, Drive(cfg.drive), opts, ib, origin=(0.5 * cfg.Sx, 0.0, 0.5 * cfg.Sz),
                 state=state, on_period=on_period, on_blowup=on_blowup, progress=progress)
    wall = st.wall_s
    arr = st.to_arrays()
    d0 = particle.d0
    w = 0.5 * cfg.ny
    dx = net_steps_stroboscopic(arr["strobe_x"])
    dxm = net_steps_minima(arr["minima_x"], x_start=float(arr["strobe_x"][0]))
    secs = arr["sections"][-2:]
    nodes = cfg.Sx * cfg.ny * cfg.Sz
    summary = {
        "model": "rbc", "method": "lbm", "params": flat, "d0": d0, "r0": cfg.r0, "t_R": cfg.t_R,
        "C1": capillary_number(cfg.u1, cfg.r0, cfg.t_R, w), "C2": capillary_number(cfg.u1 / cfg.A, cfg.r0, cfg.t_R, w),
        "chi": d0 / (2 * w), "T1_over_tR": cfg.T1 / cfg.t_R,
        "dx": dx.tolist(), "dx_minima": dxm.tolist(),
        "dx_over_d0": float(dx[-1] / d0), "dx_over_d0_mean": float(dx.mean() / d0),
        "dx_minima_over_d0": float(dxm[-1] / d0) if dxm.size else math.nan,
        "v_over_u": [float(r[5] / r[4]) for r in secs], "dy_over_d0": [float(r[7] / d0) for r in secs],
        "volume_change": float(particle.terms[2].volume(st.x) / v0 - 1),
        "steps": int(st.steps), "mlups": nodes * st.steps / max(wall, 1e-9) / 1e6, "wall_s": wall,
        "fast_forward": {"tol": cfg.fast_forward, "skipped_steps": st.skipped_steps,
                         "skipped_time_fraction": st.skipped_time / (cfg.periods * cfg.T1 * (1 + cfg.A))},
    }
    if out is not None:
        from softprop.io.hdf5 import write_trajectory
        from softprop.io.summary import write_summary

        write_trajectory(out / "trajectory.h5", st, {**flat, "model": "rbc"}, summary)
        write_summary(out / "summary.json", summary)
    return summary
