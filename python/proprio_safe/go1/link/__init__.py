"""The UDP link to the Go1 (:mod:`.connection`, either end) and the fixed-rate loop clock with
its timing statistics (:mod:`.rate`). Builds on :mod:`proprio_safe.go1.protocol`."""
