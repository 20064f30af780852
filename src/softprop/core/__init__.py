"""The run core: one loop for every engine, its state, its outputs.

- :mod:`~softprop.core.state` -- :class:`RunState` (everything needed to resume), :class:`DriverOptions`
- :mod:`~softprop.core.loop` -- :func:`run`, the section-by-section loop (sampling, minima, fast-forward,
  blow-up checks, period writers, progress)
- :mod:`~softprop.core.walled` -- the walled runs (:func:`execute_rbc`); the engines are :mod:`softprop.engines`
- :mod:`~softprop.core.writers` -- triggers and writers (checkpoint, summary, H5MD trajectory, VTK, plot)
- :mod:`~softprop.core.summary` -- the one summary schema (``schema_version``)
- :mod:`~softprop.core.execute` -- checkpoint -> run -> summary -> files, the resume path of every model
- :mod:`~softprop.core.result` -- :class:`Result`, the typed result of the Python API
"""
