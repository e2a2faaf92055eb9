"""The measuring tools behind ``pixelsand bench``, ``accuracy`` and
``stability``: benchmarks, the accuracy sweep and the isotropy measures, the
stiff and extreme cases, the invariant monitor the tests share, and the
reports they write. They use the public library only."""
