"""The Go1 low-level wire format (unitree_legged_sdk 3.8, Go1).

One packet, seen at the level each user needs:

- :mod:`.wire`: the byte layouts as packed numpy dtypes, lengths, error classes;
- :mod:`.batch`: many packets as structured arrays of physical values, every field (tests, tools);
- :mod:`.packets`: one packet as nested dataclasses, every field (a batch of one); the base packet
  that supplies what the controller does not set;
- :mod:`.codec`: the per-tick hot path, only the controller currency's fields
  (:class:`~proprio_safe.lowlevel.LowState`, :class:`~proprio_safe.lowlevel.MotorCommand`),
  through preallocated buffers and the precompiled struct layouts of :mod:`.layout`.

:mod:`.values` converts between wire fields and Python values (fixed point, float32, the
currency's checks), :mod:`.crc` is the packet CRC and :mod:`.remote` the wireless remote's 40
bytes. Pure functions of bytes and numbers: nothing here touches a socket, a clock or a thread.
"""
