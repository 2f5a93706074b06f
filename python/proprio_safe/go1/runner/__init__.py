"""The onboard runner: the 500 Hz loop and its states (:mod:`.onboard`), its configuration
(:mod:`.config`), the stand-up (:mod:`.standup`), real-time thread setup (:mod:`.realtime`) and
the wireless remote as a user interface (:mod:`.teleop`)."""
