"""numba's pipelines for compiled functions that are only ever linked into their callers.

numba links a compiled function's LLVM module into each caller and optimises and generates the
caller's code with it; yet it also optimises the function's own module (LLVM's whole module
pipeline) and generates machine code for it, which nothing runs unless Python calls the function
or its address is taken. For the per-pixel helpers that was a fifth of what compiling the sweep
cost (``docs/PERFORMANCE.md``, "No machine code for what is only linked"). A function
compiled by :data:`LinkOnlyCompiler` keeps its module as numba lowered it (with numba's
per-function passes, as any function before it is linked) and has no code of its own: its callers
optimise it in place, as before. It is cached as LLVM bitcode (numba's own kind of cached library
for that), which numba generates code for when it loads it. A parallel loop is three such parts
(its body and two wrappers), which numba makes into code of their own before linking them into the
function with the loop: :data:`LinkOnlyLoopsCompiler` lowers that function with them link-only.

What runs is the callers' code, as before, optimised by the callers' passes, none of which may
change float arithmetic (numba asks for no fast-math here): the same results (the scene hashes and
the bit-exact tests against the reference check it).
"""

from __future__ import annotations

from llvmlite import binding as ll
from numba.core import codegen, compiler, typed_passes
from numba.core.compiler_machinery import AnalysisPass, register_pass

#: the prefix of numba's names for a function's environment pointer (``BaseContext.get_env_name``)
ENV_PREFIX = "_ZN08NumbaEnv"
#: whether this numba's code library finalises through the two steps :class:`LinkOnlyLibrary` leaves out
#: (a numba without them compiles every function as numba does: ``compiled.jit`` asks, by PIPELINE)
SUPPORTED = (all(hasattr(codegen.CPUCodeLibrary, name) for name in (
    "_optimize_final_module", "_finalize_final_module", "_finalize_dynamic_globals", "_verify_declare_only_symbols",
    "serialize_using_bitcode")) and hasattr(codegen.JITCPUCodegen, "_add_module"))


class LinkOnlyLibrary(codegen.JITCodeLibrary):
    """A code library whose module is linked into callers and never made into code of its own.

    numba's ``finalize`` links what it links and then runs its two last steps, overridden here: the
    module pipeline (none) and making the module into code, of which only the function's environment
    pointer is kept (numba sets that in the JIT engine after any compile, so a module of the
    environment globals alone is added to the engine)."""

    def _optimize_final_module(self) -> None:
        pass

    def _finalize_final_module(self) -> None:
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._codegen._add_module(self._environments())
        self._codegen._engine.finalize_object()
        self._finalized = True

    def _environments(self) -> ll.ModuleRef:
        """A module that defines this library's environment globals, and nothing else."""
        lines = [f'@"{gv.name}" = common global i8* null' for gv in self._final_module.global_variables
                 if gv.name.startswith(ENV_PREFIX) and not gv.is_declaration]
        module = ll.parse_assembly("\n".join(lines))
        module.triple, module.data_layout = self._final_module.triple, self._final_module.data_layout
        return module

    def serialize_using_object_code(self) -> tuple:
        """The cached form: bitcode (there is no object code)."""
        return self.serialize_using_bitcode()


@register_pass(mutates_CFG=False, analysis_only=True)
class UseLinkOnlyLibrary(AnalysisPass):
    """Gives the function a :class:`LinkOnlyLibrary` before numba lowers it into one of its own."""

    _name = "use_link_only_library"

    def __init__(self) -> None:
        AnalysisPass.__init__(self)

    def run_pass(self, state) -> bool:
        if state.library is None:
            state.library = LinkOnlyLibrary(state.targetctx.codegen(), state.func_id.func_qualname)
            state.library.enable_object_caching()
        return False


class LinkOnlyCompiler(compiler.CompilerBase):
    """numba's nopython pipeline, lowering into a :class:`LinkOnlyLibrary` (``pipeline_class``)."""

    def define_pipelines(self) -> list:
        pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(UseLinkOnlyLibrary, typed_passes.IRLegalization)
        pm.finalize()
        return [pm]


#: how numba names the libraries of a parallel loop's parts, which only the function with the loop calls
#: (it links them): the loop's body, its gufunc wrapper and the wrapper that hands it to the threads
PARALLEL_PARTS = ("__numba_parfor_gufunc_", "<numba.np.ufunc.wrappers._GufuncWrapper", "parallelgufuncwrapper")


@register_pass(mutates_CFG=True, analysis_only=False)
class LinkOnlyParforLowering(typed_passes.NativeParforLowering):
    """numba's lowering of a function with parallel loops, whose loops' parts get :class:`LinkOnlyLibrary`:
    numba made each into code of its own before linking it into the function, which alone calls them."""

    _name = "link_only_parfor_lowering"

    def run_pass(self, state) -> bool:
        codegen = state.targetctx.codegen()
        create = codegen.create_library    # (the function's own library too, by its own name)

        def create_library(name: str, **kwargs):
            if name.startswith(PARALLEL_PARTS):
                return LinkOnlyLibrary(codegen, name, **kwargs)
            return create(name, **kwargs)

        codegen.create_library = create_library    # (numba's compiler lock is held: no other compile sees it)
        try:
            return super().run_pass(state)
        finally:
            del codegen.create_library


class LinkOnlyLoopsCompiler(compiler.CompilerBase):
    """numba's nopython pipeline, its parallel loops' parts lowered into :class:`LinkOnlyLibrary`."""

    def define_pipelines(self) -> list:
        pm = compiler.DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.passes = [(LinkOnlyParforLowering if kind is typed_passes.NativeParforLowering else kind, what)
                     for kind, what in pm.passes]
        pm.finalize()
        return [pm]


#: the ``numba.njit`` option that compiles a function as one only ever linked into its callers (none
#: where this numba is not SUPPORTED)
PIPELINE = {"pipeline_class": LinkOnlyCompiler} if SUPPORTED else {}
#: the ``numba.njit`` option for a function with parallel loops, whose loops' parts are only linked
LOOPS = {"pipeline_class": LinkOnlyLoopsCompiler} if SUPPORTED else {}
