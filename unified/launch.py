"""Compiled substeps: a substep's kernel launches recorded once into a Taichi compute graph
(ti.graph) and replayed by one call each substep.

Why: on a CPU a kernel launch from Python costs tens of microseconds, mostly marshalling its
ndarray arguments, and a substep makes 15 to 60 of them, so small scenes were launch-bound
(docs/PERFORMANCE.md, the launch table). A replayed graph launches the same compiled kernels
in the same order with the same arguments, from C++, at a few microseconds each: results are
bit-identical to launching them one by one. Kernels stay ndarray kernels, compiled once per
process and shared by every World (docs/ARCHITECTURE.md, "Execution").

`kernel` is `ti.kernel` plus one thing: while a `Recorder` is active, calling it records the
launch instead of running it. Template arguments (serial flags, force fields) are resolved at
recording, scalars are recorded as the values they had, ndarrays by identity. A group whose
substep work is not a fixed sequence of such launches (it reads results back, or its scalars
change from substep to substep) says so with `captured = False` and runs eagerly between
the recorded segments (base.Constraint.captured).
"""
import functools
import numbers

import taichi as ti
from taichi.graph import _graph
from taichi.lang import impl, kernel_impl
from taichi.lang.matrix import MatrixNdarray, VectorNdarray
from taichi.lang._ndarray import Ndarray
from taichi.lang.util import cook_dtype
from taichi.types.annotations import template
from taichi.types.ndarray_type import NdarrayType

_active = None          # the Recorder of the segment being recorded, or None


class CaptureError(RuntimeError):
    """A launch that cannot be recorded (a kernel that returns a value, an odd argument)."""


def kernel(fn):
    """Decorator: a Taichi kernel whose launches a Recorder can capture (module docstring)."""
    compiled = ti.kernel(fn)

    @functools.wraps(fn)
    def launch(*args):
        if _active is not None:
            return _active.dispatch(compiled, args)
        return compiled(*args)

    launch.taichi_kernel = compiled
    return launch


def _refuse(kernel, *args, **kw):
    raise CaptureError(f"{kernel.func.__name__} was launched while recording, but only "
                       f"unified.kernel launches can be recorded (a plain ti.kernel, "
                       f"ndarray.fill, to_numpy or from_numpy cannot); set captured = False "
                       f"on its group")


def _ndarray_arg(arr, name):
    kind = ti.graph.ArgKind.NDARRAY
    ndim = len(arr.shape)
    if isinstance(arr, VectorNdarray):
        dtype = ti.types.vector(arr.n, arr.dtype)
    elif isinstance(arr, MatrixNdarray):
        dtype = ti.types.matrix(arr.n, arr.m, arr.dtype)
    else:
        dtype = arr.dtype
    return ti.graph.Arg(kind, name, dtype=dtype, ndim=ndim)


class Recorder:
    """Records kernel launches (while active: `with recorder:`) into one graph."""

    def __init__(self):
        self._builder = ti._lib.core.GraphBuilder()
        self._symbols = {}          # id(ndarray) -> its graph argument
        self._values = {}           # argument name -> the value every replay passes
        self._keep = []             # the ndarrays, kept alive as long as the graph
        self.launches = 0

    def __enter__(self):
        global _active
        if _active is not None:
            raise CaptureError("recorders do not nest")
        _active = self
        # Any other launch while recording (a plain ti.kernel, ndarray.fill, to_numpy) would
        # run once now and be missing from every replay: refuse it.
        self._call = kernel_impl.Kernel.__call__
        kernel_impl.Kernel.__call__ = _refuse
        return self

    def __exit__(self, *exc):
        global _active
        _active = None
        kernel_impl.Kernel.__call__ = self._call

    def dispatch(self, compiled, args):
        primal = compiled._primal
        if primal.return_type:
            raise CaptureError(f"kernel {primal.func.__name__} returns a value: it cannot be "
                               f"recorded (write the result into an ndarray)")
        if len(args) != len(primal.arguments):
            raise CaptureError(f"kernel {primal.func.__name__}: expected "
                               f"{len(primal.arguments)} arguments, got {len(args)}")
        injected, symbols = [], []
        for param, value in zip(primal.arguments, args):
            anno = param.annotation
            injected.append(value)
            if isinstance(anno, template):
                continue
            if isinstance(anno, NdarrayType):
                if not isinstance(value, Ndarray):
                    raise CaptureError(f"{param.name}: expected an ndarray, got {type(value)}")
                sym = self._symbols.get(id(value))
                if sym is None:
                    sym = _ndarray_arg(value, f"a{len(self._symbols)}")
                    self._symbols[id(value)] = sym
                    self._values[sym.name] = value.arr
                    self._keep.append(value)
                symbols.append(sym)
            elif isinstance(value, numbers.Real):
                name = f"s{len(self._values)}"
                dtype = cook_dtype(anno)
                symbols.append(ti.graph.Arg(ti.graph.ArgKind.SCALAR, name, dtype))
                self._values[name] = float(value) if dtype in (ti.f32, ti.f64) else int(value)
            else:
                raise CaptureError(f"{param.name}: cannot record an argument of type "
                                   f"{type(value).__name__}")
        key = primal.ensure_compiled(*injected)
        self._builder.dispatch(primal.compiled_kernels[key], _graph.flatten_args(symbols))
        self.launches += 1

    def compile(self):
        """The recorded launches as one callable that replays them."""
        graph = self._builder.compile()
        config = impl.get_runtime().prog.config()
        values, keep = dict(self._values), list(self._keep)

        def replay():
            graph.jit_run(config, values)
        replay.launches, replay._keep = self.launches, keep
        return replay
