"""Other formats in and out: :mod:`.importers` (recordings -> a capture folder) and
:mod:`.exporters` (a result folder -> TUM, BVH, PLY, iReplica JSON)."""
