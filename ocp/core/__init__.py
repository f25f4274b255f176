"""The base every layer stands on, knowing nothing of specs or methods: the coordinate spaces
(:mod:`ocp.core.space`), rotations, time profiles and their exact derivatives, the caches (one
module owns them all), CasADi maps, the progress channel, interrupts, reading untrusted files and
YAML, the name rule, and the pydantic base types of the spec (:mod:`ocp.core.schema`)."""
