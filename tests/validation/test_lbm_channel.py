"""D3Q19 BGK channel (lbmpy): steady Poiseuille, convergence order, start-up series, stability checks."""
import math

import numpy as np
import pytest

from softprop.errors import ParameterError, SimulationError
from softprop.lbm.channel import Channel, ChannelConfig, poiseuille_force, startup_profile


def steady_error(ny, u0=1e-3, viscous_times=8.0):
    cfg = ChannelConfig(Sx=2, ny=ny, Sz=2, tau=1.0)
    ch = Channel(cfg)
    f = poiseuille_force(u0, cfg.w, cfg.eta)
    ch.set_body_force(f)
    ch.step(int(viscous_times * cfg.w**2 / cfg.nu))
    u = ch.velocity[0, :, 0, 0]
    exact = f / (2 * cfg.eta) * (cfg.w**2 - ch.y**2)
    assert np.allclose(ch.velocity[..., 1:], 0, atol=1e-12)
    return float(np.abs(u - exact).max() / exact.max())


def test_poiseuille_paper_width_below_one_percent():
    assert steady_error(47) < 0.01


def test_poiseuille_second_order_convergence():
    errs = [steady_error(n) for n in (12, 24, 48)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert errs[0] > errs[1] > errs[2]
    assert orders[-1] == pytest.approx(2.0, abs=0.3), (errs, orders)


def test_startup_against_series_solution():
    cfg = ChannelConfig(Sx=2, ny=47, Sz=2)
    ch = Channel(cfg)
    f = poiseuille_force(1e-3, cfg.w, cfg.eta)
    ch.set_body_force(f)
    T = cfg.w**2 / cfg.nu
    for frac in (0.05, 0.2, 0.6):
        ch.step(int(round(frac * T)) - ch.time)
        # the force acts from the first step: compare at t = steps (Guo's half-force shift is in u)
        exact = startup_profile(ch.y, ch.time, f, cfg.w, cfg.eta)
        u = ch.velocity[0, :, 0, 0]
        assert np.abs(u - exact).max() < 0.01 * 1e-3, frac


def test_bad_tau_and_mach_blowup():
    with pytest.raises(ParameterError, match="^tau:"):
        ChannelConfig(tau=0.5)
    ch = Channel(ChannelConfig(Sx=2, ny=12, Sz=2))
    ch.set_body_force(poiseuille_force(0.5, 6.0, ChannelConfig().eta))  # centre-line Mach ~ 0.9
    with pytest.raises(SimulationError, match="Mach"):
        ch.step(2000, check_every=50)


def test_lattice_shift_is_an_exact_translation():
    """The fast-forward's lattice shift: shifting a developed state by n sites equals having started shifted."""
    cfg = ChannelConfig(Sx=16, ny=10, Sz=8)
    a, b = Channel(cfg), Channel(cfg)
    blob = np.zeros((16, 10, 8, 3))
    blob[3:5, 4:6, 2:4, 0] = 1e-4
    a.force[...] = blob
    b.force[...] = np.roll(blob, 5, axis=0)
    a.step(200)
    b.step(200)
    a.shift_x(5)
    a.force[...] = np.roll(blob, 5, axis=0)
    a.step(50)
    b.step(50)
    assert np.allclose(a.velocity, b.velocity, rtol=0, atol=1e-15)


def test_force_drive_switch_follows_the_viscous_series():
    """After the forward->backward switch the feed-forward drive's centre-line velocity follows the analytic
    start-up series of the force jump (linearity), 63% after ~tau_1 = 4 w^2 / (pi^2 nu)."""
    from softprop.apps.experiments.validation import drive_switch_profile

    r = drive_switch_profile(ny=16, u1=2e-3, A=2.0, T1=1600, kind="force")
    lat, ser = np.asarray(r["lattice_fraction"]), np.asarray(r["series_fraction"])
    n = min(lat.size, ser.size)
    assert np.max(np.abs(lat[:n] - ser[:n])) < 0.02
    assert r["t63_over_tau1"] == pytest.approx(1.0, abs=0.1)
    pi = drive_switch_profile(ny=16, u1=2e-3, A=2.0, T1=1600, kind="pi")
    assert pi["t90_steps"] < r["t90_steps"]  # the controller sharpens the switch


@pytest.mark.parametrize("tau", [0.8, 2.0, 3.5])
def test_wall_position_bgk_closed_form_and_trt_exact(tau):
    """Halfway bounce-back: BGK's no-slip plane moves with tau as w_eff^2 = w^2 + (4/3)(tau - 1/2)^2 - 1/4
    (a closed form checked here against the lattice), TRT with the magic parameter 3/16 keeps it at w."""
    from softprop.lbm.channel import steady_wall_position

    w = 4.0
    bgk = steady_wall_position(Channel(ChannelConfig(Sx=2, ny=8, Sz=2, tau=tau)), 1e-6)
    trt = steady_wall_position(Channel(ChannelConfig(Sx=2, ny=8, Sz=2, tau=tau, collision="trt")), 1e-6)
    assert bgk**2 == pytest.approx(w**2 + 4.0 / 3.0 * (tau - 0.5) ** 2 - 0.25, rel=1e-9)
    assert trt == pytest.approx(w, rel=1e-12)
    assert abs(bgk - w) > 1e-3 * w  # the difference the option is for


def test_unknown_collision_refused():
    with pytest.raises(ParameterError, match="collision"):
        ChannelConfig(collision="mrt")


def test_periodic_start_is_periodic_from_the_first_period():
    """The bare channel started in periodic_profile repeats itself from the first cycle (to the lattice's
    discretisation of the series), where a start from rest is still 14% of u1 away after one cycle."""
    from softprop.lbm.channel import periodic_profile

    cfg = ChannelConfig(Sx=2, ny=12, Sz=2)
    u1, T1, T2 = 2e-3, 40, 80  # sections comparable to the viscous time 4 w^2/(pi^2 nu) = 88 steps
    f = [poiseuille_force(u1, cfg.w, cfg.eta), poiseuille_force(-u1 / 2, cfg.w, cfg.eta)]
    change = {}
    for start in ("rest", "periodic"):
        ch = Channel(cfg)
        if start == "periodic":
            ch.set_velocity_profile(periodic_profile(ch.y, f, [T1, T2], cfg.w, cfg.eta))
        u0 = ch.velocity[0, :, 0, 0].copy()
        for fk, n in zip(f, (T1, T2)):
            ch.set_body_force(fk)
            ch.step(n)
        change[start] = float(np.abs(ch.velocity[0, :, 0, 0] - u0).max() / u1)
    assert change["periodic"] < 3e-3 and change["rest"] > 0.1, change
    # and the series' limit of long sections is the steady flow of the last one
    y = np.linspace(-0.9, 0.9, 5) * cfg.w
    steady = f[1] / (2 * cfg.eta) * (cfg.w**2 - y**2)
    assert np.allclose(periodic_profile(y, f, [1e7, 2e7], cfg.w, cfg.eta), steady, rtol=1e-6)


@pytest.mark.parametrize("streaming", ["pull", "aa"])
def test_openmp_threads_give_the_same_fluid(streaming):
    """threads is a runtime setting: every node is updated independently, so 2 threads give the serial result
    to round-off (gcc outlines the OpenMP loop and contracts its arithmetic differently: bit for bit only for the
    pull kernel without parameters, the state before the body force became a kernel parameter)."""
    out = []
    for threads in (1, 2):
        cfg = ChannelConfig(Sx=8, ny=6, Sz=8, threads=threads, streaming=streaming)
        ch = Channel(cfg)
        rng = np.random.default_rng(3)
        ch.force[...] = 1e-6 * rng.normal(size=ch.force.shape)
        ch.body_force = 1e-6
        ch.step(25)
        out.append(ch.dh.cpu_arrays["src"].copy())
    assert np.abs(out[0] - out[1]).max() < 1e-13 * np.abs(out[0]).max()
    with pytest.raises(ParameterError, match="threads"):
        ChannelConfig(threads=0)


def _random_forced(cfg, steps, shift=None):
    ch = Channel(cfg)
    rng = np.random.default_rng(5)
    force = 1e-5 * rng.normal(size=ch.force.shape)
    ch.force[...] = force
    ch.step(steps[0])
    if shift is not None:
        ch.shift_x(shift)
        ch.force[...] = np.roll(force, shift, axis=0)
    ch.step(steps[1])
    return ch.velocity.astype(float), ch


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("steps", [(20, 7), (21, 7)], ids=["shift-after-even-count", "shift-after-odd-count"])
def test_in_place_aa_pattern_is_the_pull_pattern(precision, steps):
    """AA (one array, even/odd kernels, lbmpy's in-place bounce-back and periodic copies) gives the pull
    pattern's flow to round-off, also across a fast-forward lattice shift at either parity (where the odd kernel
    has left PDFs in the ghost layers)."""
    ref, _ = _random_forced(ChannelConfig(Sx=12, ny=8, Sz=10, precision=precision), steps, shift=5)
    aa, ch = _random_forced(ChannelConfig(Sx=12, ny=8, Sz=10, precision=precision, streaming="aa"), steps, shift=5)
    assert "dst" not in ch.dh.array_names
    scale = np.abs(ref).max()
    assert scale > 1e-6
    tol = 1e-12 if precision == "double" else 1e-5
    assert np.abs(aa - ref).max() < tol * scale


def test_single_precision_poiseuille_and_unknown_options():
    """float32 (zero-centred PDFs) keeps the steady Poiseuille profile to the double result's level."""
    out = {}
    for precision in ("double", "single"):
        cfg = ChannelConfig(Sx=2, ny=16, Sz=2, precision=precision, streaming="aa")
        ch = Channel(cfg)
        assert ch.velocity.dtype == (np.float64 if precision == "double" else np.float32)
        f = poiseuille_force(1e-3, cfg.w, cfg.eta)
        ch.set_body_force(f)
        ch.step(int(8 * cfg.w**2 / cfg.nu))
        exact = f / (2 * cfg.eta) * (cfg.w**2 - ch.y**2)
        out[precision] = float(np.abs(ch.velocity[0, :, 0, 0] - exact).max() / exact.max())
    assert out["double"] < 2e-3
    assert abs(out["single"] - out["double"]) < 1e-4, out
    with pytest.raises(ParameterError, match="^streaming:"):
        ChannelConfig(streaming="push")
    with pytest.raises(ParameterError, match="^precision:"):
        ChannelConfig(precision="half")


def test_loading_the_lattice_kernels_leaves_the_floating_point_environment_alone():
    """pystencils' default -Ofast links gcc's crtfastmath.o, which turns on flush-to-zero for the whole process
    when the module loads; softprop's kernels (and the wall kernels) are built without it. In a fresh process:
    a subnormal survives building and stepping a channel with walls, in both precisions."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from softprop.lbm.channel import Channel, ChannelConfig\n"
            "tiny = sys.float_info.min\n"
            "assert np.float64(tiny) / 4.0 > 0.0\n"
            "for p in ('single', 'double'):\n"
            "    ch = Channel(ChannelConfig(Sx=8, ny=8, Sz=8, streaming='aa', precision=p))\n"
            "    ch.step(2)\n"
            "    assert np.float64(tiny) / 4.0 > 0.0, p\n"
            "    assert np.float32(np.finfo(np.float32).tiny) / np.float32(4.0) > 0.0, p\n"
            "print('ok')\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


@pytest.mark.parametrize("streaming,precision", [("aa", "double"), ("pull", "single")])
def test_field_bytes_is_what_the_channel_allocates(streaming, precision):
    # the memory refusal (a box beyond this machine's memory) is computed from field_bytes before allocating
    cfg = ChannelConfig(Sx=6, ny=5, Sz=4, streaming=streaming, precision=precision)
    ch = Channel(cfg)
    assert sum(a.nbytes for a in ch.dh.cpu_arrays.values()) == cfg.field_bytes


def test_a_failed_allocation_is_a_one_line_parameter_error(monkeypatch):
    import softprop.lbm.channel as channel

    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(channel, "_data_handling", no_memory)
    with pytest.raises(ParameterError, match=r"^Sx: the 9 x 5 x 4 lattice .* allocation failed") as e:
        Channel(ChannelConfig(Sx=9, ny=5, Sz=4))
    assert e.value.__suppress_context__
    # no bound from the physical memory here: the allocation failed below it
    assert "valid" not in str(e.value)
