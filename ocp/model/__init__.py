"""The system a method solves: the :class:`~ocp.model.system.System` built once from a spec
(nodes, phases and signals, grid, arms), its elastic model as named CasADi Functions
(:mod:`ocp.model.elastic`) and the phase :class:`~ocp.model.task.Task` that is all a method sees."""
