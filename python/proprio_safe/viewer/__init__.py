"""The live viewer (``proprio-safe view``): MuJoCo's passive viewer stepping the simulator and
the controller, with keyboard teleop and overlays of the controller's beliefs.

Modules: :mod:`.keys` (key map, teleop state, scripts), :mod:`.overlays` (pure geom builders),
:mod:`.hud` (HUD text), :mod:`.camera` (follow camera), :mod:`.session` (simulator + controller),
:mod:`.record` (MP4 of what is shown), :mod:`.app` (the window loop), :mod:`.cli`.
"""
