"""Flush-to-zero control for the compiled kernel.

The implicit solve spreads every disturbance over the whole line with an
exponentially decaying tail; where that tail underflows, subnormal numbers
appear, and on x86 each operation on one costs ~100 times a normal one (it
doubled the cost of a step). The kernel therefore runs with the SSE
flush-to-zero and denormals-are-zero bits set and restores the caller's MXCSR
on exit. Values below ~2e-308 carry no physics; results stay deterministic.
On other architectures, and with ``NUMBA_DISABLE_JIT=1`` (the kernel then runs
as plain Python, to step through it or measure its coverage), the functions
are no-ops.
"""

from __future__ import annotations

import platform

import numpy as np
from numba import config, njit, types

FTZ_DAZ = np.uint32(0x8040)

if config.DISABLE_JIT:  # intrinsics cannot run in the interpreter

    def get_mxcsr():
        return np.uint32(0)

    def set_mxcsr(val):
        return None

elif platform.machine().lower() in ("x86_64", "amd64"):
    from llvmlite import ir
    from numba.core import cgutils
    from numba.extending import intrinsic

    def _mxcsr_call(builder, name, ptr):
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, name)
        builder.call(fn, [builder.bitcast(ptr, ir.IntType(8).as_pointer())])

    @intrinsic
    def get_mxcsr(typingctx):
        def codegen(context, builder, signature, args):
            ptr = cgutils.alloca_once(builder, ir.IntType(32))
            _mxcsr_call(builder, "llvm.x86.sse.stmxcsr", ptr)
            return builder.load(ptr)

        return types.uint32(), codegen

    @intrinsic
    def set_mxcsr(typingctx, val):
        def codegen(context, builder, signature, args):
            ptr = cgutils.alloca_once(builder, ir.IntType(32))
            builder.store(args[0], ptr)
            _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", ptr)
            return context.get_dummy_value()

        return types.void(types.uint32), codegen

else:  # pragma: no cover - other architectures

    @njit(cache=True)
    def get_mxcsr():
        return np.uint32(0)

    @njit(cache=True)
    def set_mxcsr(val):
        return None
