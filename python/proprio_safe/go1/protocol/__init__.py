"""The Go1 low-level wire format (unitree_legged_sdk 3.8, Go1): packet layouts (:mod:`.wire`),
the CRC (:mod:`.crc`), field values and the controller currency (:mod:`.values`), the per-tick
codec (:mod:`.codec`, with its precompiled :mod:`.layout`), whole packets (:mod:`.packets`),
batches of packets (:mod:`.batch`) and the wireless remote's bytes (:mod:`.remote`).

Pure functions of bytes and numbers: nothing here touches a socket, a clock or a thread."""
