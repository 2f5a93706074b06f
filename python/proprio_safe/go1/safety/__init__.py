"""Safety of outgoing commands: the SDK's own safety functions and the torque and finiteness
guards (:mod:`.sdk`), and the runner's per-command checks and communication watchdog
(:mod:`.guard`)."""
