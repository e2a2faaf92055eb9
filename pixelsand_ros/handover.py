"""Which backend runs a :class:`~pixelsand_ros.simulation.Simulation`, and the hand-over to the
compiled CPU backend once its step, compiled in the background, is ready."""

from __future__ import annotations

from . import backends
from .backends import Backend
from .config import SimConfig


def _not_compiled(running: str, error: str) -> backends.Choice:
    """The backend that goes on where the CPU step failed to compile, saying why."""
    return backends.Choice(running, f"the CPU step did not compile ({error})")


class Preparation:
    """The backend of a configuration made ready while another simulation goes on running (a scene
    switch), for ``Simulation(config, prepared=...)``, which then starts on it at once.

    Where the compiled CPU backend is chosen, its step is compiled in a child process (unless it is
    cached) and loaded on a thread (``cpu.warm.Compilation``): :meth:`done` says when. Any other
    backend is made when it is taken, on the taker's thread (a GL context belongs to the thread
    that made it; the numpy reference is ready at once). ValueError at once where it would not fit
    in memory beside what runs now.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.choice = self.check_room(config)
        self.compilation = (backends.compile_in_background(config, in_child=not backends.compiled_ready(config))
                            if self.choice.name == "cpu" else None)

    @staticmethod
    def check_room(config: SimConfig) -> backends.Choice:
        """The backend a Preparation of ``config`` makes, or ValueError where it would not fit in
        memory beside what runs now (what the constructor checks first)."""
        choice = backends.choose(config)
        backends.check_memory(config, [choice])
        return choice

    def done(self) -> bool:
        """Whether :meth:`take` would wait for nothing (but, for GL, the making of the backend)."""
        return self.compilation is None or self.compilation.done()

    def take(self) -> tuple[backends.Choice, backends.Choice, Backend]:
        """(the backend chosen, the one that runs, its object), waiting for the compile if it is under
        way; a step that failed to compile leaves the backend that is ready at once, saying why."""
        if self.compilation is None:
            return self.choice, self.choice, backends.make(self.config, self.choice)
        compilation, self.compilation = self.compilation, None    # (its backend is the taker's now)
        compilation.wait()
        if compilation.backend is not None:
            return self.choice, self.choice, compilation.backend
        ready = backends.fallback(self.config)
        running = _not_compiled(ready.name, compilation.error)
        return running, running, backends.make(self.config, ready)

    def cancel(self) -> None:
        """Stop a compile under way and give back what it made (nothing is taken from it after)."""
        if self.compilation is not None:
            self.compilation.cancel()


class Handover:
    """The backend a simulation runs on (:attr:`backend`).

    With ``background_compile``, where the compiled CPU backend is chosen but its step for this
    configuration is not cached yet, it starts on a backend that is ready at once (GL where a
    context can be made, else the numpy reference) while a child process compiles (unless the
    two backends would not fit in memory at once), and :meth:`poll` hands the state over to the CPU backend once that is done: bit for bit what it
    would have been (the backends agree).
    """

    def __init__(self, config: SimConfig, background_compile: bool, prepared: Preparation | None = None):
        self.compiled_after: float | None = None
        self.compilation = None    # the CPU backend being compiled, while another one runs
        if prepared is not None:
            self.choice, self.running, self.backend = prepared.take()
            return
        self.choice = backends.choose(config)
        self.running = self.choice
        if background_compile and self.choice.name == "cpu" and not backends.compiled_ready(config):
            ready = backends.fallback(config)
            try:
                backends.check_memory(config, [ready, self.choice])
                self.running = ready
            except ValueError:    # no room for two backends at once: compile before the first step
                pass
        if self.running == self.choice:    # (where two run, both were found room for above)
            backends.check_memory(config, [self.choice])
        else:
            self.compilation = backends.compile_in_background(config)
        self.backend: Backend = backends.make(config, self.running)

    @property
    def compiling(self) -> bool:
        """Whether the CPU step compiles in the background while another backend runs."""
        return self.compilation is not None

    @property
    def reason(self) -> str:
        """Why this backend runs, and whether the CPU step is compiling or how long it took."""
        if self.compilation is not None:
            return (f"{self.choice.reason}; compiling the CPU step for this feature set (first start): on "
                    f"{self.running.name} until it is ready")
        if self.compiled_after is not None:
            return f"{self.choice.reason}; on cpu after {self.compiled_after:.1f} s on {self.running.name}"
        return self.choice.reason

    def poll(self) -> None:
        """Between two steps: once the background compile is done, go on on the CPU backend from the
        state the running backend reached; if it failed, the running backend goes on and says why."""
        if self.compilation is None or not self.compilation.done():
            return
        compilation, self.compilation = self.compilation, None
        if compilation.backend is None:
            self.running = self.choice = _not_compiled(self.running.name, compilation.error)
            return
        self._go_on_on(compilation.backend)
        self.compiled_after = compilation.seconds

    def rebuild(self, config: SimConfig, prepared: Preparation | None = None) -> None:
        """Go on on a backend built for ``config`` (the one ``prepared`` made ready, else one of the
        kind that runs, made now) from the state the running one reached, bit for bit. A compile
        under way was for the old configuration: one for the new one takes its place."""
        if prepared is not None:
            self.choice, self.running, backend = prepared.take()
        else:
            backend = backends.make(config, self.running)
        self._go_on_on(backend)
        if self.compilation is not None:
            self.compilation.cancel()
            self.compilation = backends.compile_in_background(config) if self.running != self.choice else None

    def _go_on_on(self, backend: Backend) -> None:
        """Hand the state over to ``backend``, bit for bit, and run on it from now on."""
        backend.import_state(self.backend.export_state())
        self.backend.close()
        self.backend = backend

    def close(self) -> None:
        """Cancel a compile under way and release the backend."""
        if self.compilation is not None:
            self.compilation.cancel()
            self.compilation = None
        self.backend.close()
