r"""The immersed-boundary coupling on a CUDA device (cupy): spreading, clearing and interpolation on fields that
live on the GPU.

The node positions and forces stay on the host (the membrane forces are computed there, :mod:`softprop.models.mechanics`);
each step only the kernel supports of the nodes (weights (3, width, N) and first indices (3, N), computed on the
host by :meth:`softprop.lbm.ibm.ImmersedBoundary.support`), the nodal forces (3, N) and the interpolated velocities
(3, N) cross the bus: ~100 kB for 642 nodes, no field copies. Spreading runs one thread per (node, support point)
and adds with ``atomicAdd`` (nodes share lattice points); clearing writes zeros on the same points; interpolation
runs one thread per node. The lattice field is addressed through its strides (in elements), so the kernels work
on the interior view of a ghost-layered pystencils array.

:func:`ib_source` is the CUDA source (for a compile check without a GPU: NVRTC needs no device).
"""
from __future__ import annotations

import numpy as np

_SOURCE = r"""
typedef REAL real;

__device__ __forceinline__ long long wrap(long long i, long long n) { return i >= n ? i - n : i; }

// thread t = node n * width^3 + point: spread (clear = 0) or zero the field on the support
extern "C" __global__ void ib_spread(const double* __restrict__ F, const double* __restrict__ w,
                                     const long long* __restrict__ start, int N, int width,
                                     real* __restrict__ field, long long sx, long long sy, long long sz,
                                     long long sc, long long Sx, long long ny, long long Sz, int clear)
{
    long long t = (long long) blockIdx.x * blockDim.x + threadIdx.x;
    long long per = (long long) width * width * width;
    if (t >= (long long) N * per) return;
    int n = (int) (t / per);
    int p = (int) (t % per);
    int a = p % width, b = (p / width) % width, c = p / (width * width);
    long long j = start[N + n] + b;
    if (j < 0 || j >= ny) return;  // beyond the walls: dropped
    long long i = wrap(start[n] + a, Sx);
    long long k = wrap(start[2 * N + n] + c, Sz);
    real* q = field + i * sx + j * sy + k * sz;
    if (clear) {
        q[0] = (real) 0; q[sc] = (real) 0; q[2 * sc] = (real) 0;
        return;
    }
    // w is (3, width, N): w[d, m, n] at (d * width + m) * N + n
    double wgt = w[a * N + n] * w[(width + b) * N + n] * w[(2 * width + c) * N + n];
    atomicAdd(q, (real) (wgt * F[n]));
    atomicAdd(q + sc, (real) (wgt * F[N + n]));
    atomicAdd(q + 2 * sc, (real) (wgt * F[2 * N + n]));
}

// one thread per node: out (3, N) = sum over the support of w u
extern "C" __global__ void ib_interpolate(const real* __restrict__ u, const double* __restrict__ w,
                                          const long long* __restrict__ start, int N, int width,
                                          long long sx, long long sy, long long sz, long long sc,
                                          long long Sx, long long ny, long long Sz, double* __restrict__ out)
{
    int n = blockIdx.x * blockDim.x + threadIdx.x;
    if (n >= N) return;
    double s0 = 0.0, s1 = 0.0, s2 = 0.0;
    for (int c = 0; c < width; ++c) {
        long long k = wrap(start[2 * N + n] + c, Sz);
        for (int b = 0; b < width; ++b) {
            long long j = start[N + n] + b;
            if (j < 0 || j >= ny) continue;
            double wbc = w[(width + b) * N + n] * w[(2 * width + c) * N + n];
            for (int a = 0; a < width; ++a) {
                long long i = wrap(start[n] + a, Sx);
                const real* q = u + i * sx + j * sy + k * sz;
                double wgt = w[a * N + n] * wbc;
                s0 += wgt * (double) q[0];
                s1 += wgt * (double) q[sc];
                s2 += wgt * (double) q[2 * sc];
            }
        }
    }
    out[n] = s0; out[N + n] = s1; out[2 * N + n] = s2;
}
"""

_THREADS = 128


def ib_source(dtype) -> str:
    """The CUDA source of the immersed-boundary kernels for fields of ``dtype`` (float64 or float32)."""
    real = {np.dtype(np.float64): "double", np.dtype(np.float32): "float"}[np.dtype(dtype)]
    return f"#define REAL {real}\n" + _SOURCE


class DeviceCoupling:
    """Spreading, clearing and interpolation on device fields of one dtype (kernels compiled once by cupy)."""

    def __init__(self, dtype):
        import cupy

        self.cp = cupy
        self.dtype = np.dtype(dtype)
        module = cupy.RawModule(code=ib_source(self.dtype), options=("-std=c++17",))
        self._spread = module.get_function("ib_spread")
        self._interp = module.get_function("ib_interpolate")
        self._support = None  # (host Support, its device arrays): spreading and interpolation share one upload

    def _device_support(self, support):
        if self._support is None or self._support[0] is not support:
            w = self.cp.asarray(np.ascontiguousarray(support.weights, dtype=np.float64))
            start = self.cp.asarray(np.ascontiguousarray(support.start, dtype=np.int64))
            self._support = (support, w, start)
        return self._support[1], self._support[2]

    def _geometry(self, field):
        st = [s // field.itemsize for s in field.strides]
        Sx, ny, Sz = field.shape[:3]
        return (np.int64(st[0]), np.int64(st[1]), np.int64(st[2]), np.int64(st[3]), np.int64(Sx), np.int64(ny),
                np.int64(Sz))

    def spread(self, F, support, field, clear: bool = False) -> None:
        """Add the nodal forces F (3, N), host) at ``support`` into the device field (Sx, ny, Sz, 3), or zero the
        field on the support (``clear``)."""
        if field.dtype != self.dtype:
            raise ValueError(f"field dtype {field.dtype} is not this coupling's {self.dtype}")
        w, start = self._device_support(support)
        N, width = support.start.shape[1], support.weights.shape[1]
        Fd = self.cp.asarray(np.ascontiguousarray(F, dtype=np.float64)) if not clear else w
        total = N * width**3
        self._spread(((total + _THREADS - 1) // _THREADS,), (_THREADS,),
                     (Fd, w, start, np.int32(N), np.int32(width), field, *self._geometry(field), np.int32(clear)))

    def interpolate(self, u, support, out: np.ndarray) -> np.ndarray:
        """The device velocity field u (Sx, ny, Sz, 3) at the nodes of ``support``, into the host array out (3, N)."""
        w, start = self._device_support(support)
        N, width = support.start.shape[1], support.weights.shape[1]
        od = self.cp.empty((3, N), dtype=np.float64)
        self._interp(((N + _THREADS - 1) // _THREADS,), (_THREADS,),
                     (u, w, start, np.int32(N), np.int32(width), *self._geometry(u), od))
        out[...] = od.get()
        return out
