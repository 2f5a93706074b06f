"""A MuJoCo Go1 on the robot side of the UDP link (:mod:`.server`) and the ring of commands it
received (:mod:`.command_history`).

The only part of :mod:`proprio_safe.go1` that imports MuJoCo; the driver never imports it."""
