"""A least-recently-used cache bounded by the bytes of what it holds (pure Python, no bpy):
for values whose size varies by orders of magnitude (a patch's mesh arrays: a few kB to tens
of MB), where a bound on the number of entries bounds nothing."""

from __future__ import annotations

from collections import OrderedDict


class ByteCache:
    """``get(key)`` (None when absent) and ``put(key, value, nbytes)``; the least recently used
    entries are dropped while the total exceeds ``max_bytes``; a value larger than that alone
    is not kept."""

    def __init__(self, max_bytes: int):
        self.max_bytes = int(max_bytes)
        self._entries: OrderedDict = OrderedDict()  # key -> (value, nbytes)
        self.nbytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key):
        entry = self._entries.get(key)
        if entry is None:
            return None
        self._entries.move_to_end(key)
        return entry[0]

    def put(self, key, value, nbytes: int) -> None:
        nbytes = int(nbytes)
        old = self._entries.pop(key, None)
        if old is not None:
            self.nbytes -= old[1]
        if nbytes > self.max_bytes:
            return
        self._entries[key] = (value, nbytes)
        self.nbytes += nbytes
        while self.nbytes > self.max_bytes:
            _, (_, dropped) = self._entries.popitem(last=False)
            self.nbytes -= dropped

    def clear(self) -> None:
        self._entries.clear()
        self.nbytes = 0


class EntryCache(ByteCache):
    """A least-recently-used cache of at most ``max_entries`` entries: a ``ByteCache`` whose
    every entry weighs one, for values of about one size."""

    def __init__(self, max_entries: int):
        super().__init__(max_entries)

    def put(self, key, value, nbytes: int = 1) -> None:
        super().put(key, value, 1)
