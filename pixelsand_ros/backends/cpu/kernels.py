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

A function whose last argument is :class:`Packed` takes the rest of its arguments with their types
erased: its caller's caller stores them in its own frame with :func:`pack`, which gives two int64s,
their address and a key of their types, that code in between hands on without being compiled for
those types; :func:`call_packed` calls the function with them (checking the key as :func:`call_at`
does), and the function reads them with :func:`unpack`. So the parallel loop over bands, which only
hands the sweep's arguments on, is compiled once for every configuration (batch.sweep_bands), not
once a sweep.
"""

from __future__ import annotations

import hashlib

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic, models, register_model

from ...link_only import LinkOnlyLibrary


class Packed(types.Type):
    """The type of a pointer to a tuple of arguments of the types ``of`` (a numba Tuple), made by
    :func:`pack` and read by :func:`unpack`."""

    def __init__(self, of: types.BaseTuple) -> None:
        self.of = of
        super().__init__(name=f"Packed({of})")

    @property
    def key(self):
        return self.of


register_model(Packed)(models.OpaqueModel)
#: the mask of a positive int64
POSITIVE = (1 << 63) - 1


def _digest(things) -> int:
    return int.from_bytes(hashlib.sha256(str(tuple(things)).encode()).digest()[:8], "little")


def signature_key(argtypes: tuple) -> int:
    """A key of a signature's argument types (a positive int64); of one whose last is :class:`Packed`,
    the key of the others mixed with that of the packed types (what :func:`call_packed` checks)."""
    *lead, last = argtypes
    if isinstance(last, Packed):
        return (_lead_key(lead) ^ _digest(last.of.types)) & POSITIVE
    return _digest(argtypes) >> 1


def _lead_key(lead) -> int:
    """The part of a packed signature's key its arguments before the packed tuple make."""
    return _digest((*lead, "packed"))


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


def _star_args(args: tuple) -> types.StarArgTuple:
    """An intrinsic's ``*args`` as one StarArgTuple (as numba types a call it lowers, or as one)."""
    return args[0] if len(args) == 1 and isinstance(args[0], types.StarArgTuple) else types.StarArgTuple(args)


def _call_entry(context, builder, entry_type, entry, expected, argtypes: tuple, values: list, called_with: str):
    """The code of a call through ``entry`` (an :func:`entry`'s value) with ``values`` of ``argtypes``:
    TypeError where the entry's key is not ``expected`` (an LLVM int64), else its int64 result (an
    error it raises goes on up)."""
    words = context.make_array(entry_type)(context, builder, entry).data
    given = builder.load(cgutils.gep(builder, words, 1))
    with cgutils.if_unlikely(builder, builder.icmp_signed("!=", given, expected)):
        context.call_conv.return_user_exc(builder, TypeError, (
            f"a kernel compiled for other argument types was called with {called_with}",))
    fnty = context.call_conv.get_function_type(types.int64, argtypes)
    status, result = context.call_conv.call_function(
        builder, builder.inttoptr(builder.load(words), fnty.as_pointer()), types.int64, argtypes, values)
    with cgutils.if_unlikely(builder, status.is_error):
        context.call_conv.return_status_propagate(builder, status)
    return result


@intrinsic
def call_at(typingctx, where, *args):
    """The function at ``where`` (its :func:`entry`) called with ``args``; returns its int64. Raises
    TypeError where it was compiled for other argument types."""
    args = _star_args(args)
    argtypes = tuple(args.types)
    key = signature_key(argtypes)

    def codegen(context, builder, signature, values):
        word = context.get_value_type(types.int64)
        return _call_entry(context, builder, signature.args[0], values[0], word(key), argtypes,
                           cgutils.unpack_tuple(builder, values[1], len(argtypes)), str(argtypes))

    return types.int64(where, args), codegen


def _block(context, of: tuple) -> tuple:
    """numba's packer of arguments of the types ``of`` (it passes them as flat values, a scalar each), and
    the LLVM struct that holds those values. (Stored and loaded a scalar at a time: records of records
    stored and loaded as whole LLVM values took LLVM seconds longer to compile.)"""
    packer = context.get_arg_packer(of)
    return packer, ir.LiteralStructType(list(packer.argument_types))


def _storer(module: ir.Module, block: ir.LiteralStructType, key: int) -> ir.Function:
    """A function of the module that stores its arguments into the block its first points to, kept out of
    its callers (noinline): those stores in a batch's loop took LLVM a third of a second longer to
    compile there."""
    name = f"pixelsand_pack_{key:016x}"
    if name in module.globals:
        return module.globals[name]
    store = ir.Function(module, ir.FunctionType(ir.VoidType(), [block.as_pointer(), *block.elements]), name)
    store.linkage = "internal"
    store.attributes.add("noinline")
    builder = ir.IRBuilder(store.append_basic_block())
    for i, value in enumerate(store.args[1:]):
        builder.store(value, cgutils.gep_inbounds(builder, store.args[0], 0, i))
    builder.ret_void()
    return store


@intrinsic
def pack(typingctx, *args):
    """The arguments ``args`` stored in the caller's frame, as (their address, the key of their types):
    two int64s, valid until the caller returns, for :func:`call_packed` (and :func:`unpack`, which
    gives them back as a tuple)."""
    args = _star_args(args)
    key = _digest(args.types)

    def codegen(context, builder, signature, values):
        packer, block = _block(context, args.types)
        where = cgutils.alloca_once(builder, block)    # (in the entry block)
        store = _storer(builder.module, block, key)
        builder.call(store, [where, *packer.as_arguments(builder, cgutils.unpack_tuple(builder, values[0]))])
        word = context.get_value_type(types.int64)
        return context.make_tuple(builder, signature.return_type, (builder.ptrtoint(where, word), word(key & POSITIVE)))

    return types.UniTuple(types.int64, 2)(args), codegen


@intrinsic
def unpack(typingctx, packed):
    """The tuple a :class:`Packed` argument points to (a new reference where numba counts them)."""
    if not isinstance(packed, Packed):
        return None

    def codegen(context, builder, signature, values):
        packer, block = _block(context, packed.of.types)
        at = builder.bitcast(values[0], block.as_pointer())
        members = packer.from_arguments(builder, [builder.load(cgutils.gep_inbounds(builder, at, 0, i))
                                                  for i in range(len(block.elements))])
        value = context.make_tuple(builder, packed.of, members)
        return impl_ret_borrowed(context, builder, packed.of, value)

    return packed.of(packed), codegen


@intrinsic
def call_packed(typingctx, where, *args):
    """The function at ``where`` (its :func:`entry`, compiled with a :class:`Packed` last argument) called
    with ``args``: the arguments before that one, then the address and the key :func:`pack` made of it;
    returns its int64. Raises TypeError where it was compiled for other argument types."""
    args = _star_args(args)
    lead = tuple(args.types[:-2])
    lead_key = _lead_key(lead)

    def codegen(context, builder, signature, values):
        *firsts, address, key = cgutils.unpack_tuple(builder, values[1], len(args.types))
        expected = builder.and_(builder.xor(key, key.type(lead_key)), key.type(POSITIVE))
        packed = builder.inttoptr(address, context.get_value_type(types.voidptr))
        return _call_entry(context, builder, signature.args[0], values[0], expected, (*lead, types.voidptr),
                           [*firsts, packed], f"{lead} and packed arguments")

    return types.int64(where, args), codegen
