"""Motion planning by composing verified gaits: motion primitives, their symmetries, a search
over SE(2) and the composition of a plan (above :mod:`rollerblader_ocp.ocp`)."""
