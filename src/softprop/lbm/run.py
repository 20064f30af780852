"""Transitional: the walled run moved to :mod:`softprop.core.walled` and the engines' builders to
:mod:`softprop.engines`."""
from softprop.config import MACH_MAX, RbcLbmConfig
from softprop.config import resolve_rbc_lbm as resolve
from softprop.core.walled import execute_rbc, simulate_rbc
from softprop.engines import bim, slit
from softprop.engines.common import check_step_cap, loop_options, walled_regime
from softprop.engines.lbm import measure_mlups


def build_engine(cfg):
    from softprop.engines.lbm import make

    e = make(cfg)
    return e, e.waveform


def _pair(make):
    def build(cfg):
        e = make(cfg)
        return e, e.system.waveform
    return build


build_slit_engine = _pair(slit.make)
build_bim_engine = _pair(bim.make)
QUASI_STEADY_BUILDERS = {slit.SlitEngine.name: build_slit_engine, bim.BimEngine.name: build_bim_engine}
