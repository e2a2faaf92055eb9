"""Compiled functions called through their address, so that a caller is compiled without them.

numba links everything a compiled function calls into that function's own code, and optimises
and generates it again there: the sweep, called from the parallel loop over bands and that from
the batch, was generated six times, and once more for every set of force families the batch was
compiled for. A function compiled on its own for one signature (or loaded from the disk cache)
is known by its :func:`entry` (its address and a key of its signature, two int64s); the code
that calls it takes that as an argument and calls it with :func:`call_at`, which checks the key,
so a call with other argument types than the ones it was compiled for raises instead of running
the wrong code. (The address is an argument, not a constant, because numba would not cache code
that holds an address.)
"""

from __future__ import annotations

import hashlib

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ...link_only import LinkOnlyLibrary


def signature_key(argtypes: tuple) -> int:
    """A key of a signature's argument types (a positive int64)."""
    digest = hashlib.sha256(str(tuple(argtypes)).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def entry(function, argtypes: tuple) -> np.ndarray:
    """``function`` (compiled with ``compiled.jit``, returning an int64) compiled for ``argtypes``
    (or loaded from the disk cache), as :func:`call_at` takes it: int64[2], its address and the key
    of its signature."""
    argtypes = tuple(argtypes)
    function.compile(argtypes)
    result = function.overloads[argtypes]
    if isinstance(result.library, LinkOnlyLibrary):
        raise ValueError(f"{function.py_func.__qualname__} has no code of its own to call: compile it with "
                         "compiled.jit(addressed=True)")
    address = result.library.get_pointer_to_function(result.fndesc.mangled_name)
    return np.array([address, signature_key(argtypes)], np.int64)


@intrinsic
def call_at(typingctx, where, *args):
    """The function at ``where`` (its :func:`entry`) called with ``args``; returns its int64. Raises
    TypeError where it was compiled for other argument types."""
    (args,) = args if len(args) == 1 and isinstance(args[0], types.StarArgTuple) else (types.StarArgTuple(args),)
    argtypes = tuple(args.types)
    key = signature_key(argtypes)

    def codegen(context, builder, signature, values):
        words = context.make_array(signature.args[0])(context, builder, values[0]).data
        address, given = builder.load(words), builder.load(cgutils.gep(builder, words, 1))
        with cgutils.if_unlikely(builder, builder.icmp_signed("!=", given, given.type(key))):
            context.call_conv.return_user_exc(builder, TypeError, (
                f"a kernel compiled for other argument types was called with {argtypes}",))
        fnty = context.call_conv.get_function_type(types.int64, argtypes)
        status, result = context.call_conv.call_function(
            builder, builder.inttoptr(address, fnty.as_pointer()), types.int64, argtypes,
            cgutils.unpack_tuple(builder, values[1], len(argtypes)))
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return result

    return types.int64(where, args), codegen
