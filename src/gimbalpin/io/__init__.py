"""Files in and out.

:mod:`.reading` is the one reader of input files (regular files, size limits, UTF-8);
:mod:`.writing` the one output transaction (a temporary file, fsync, rename: nothing
half-written); :mod:`.paths` the check that an output never replaces an input.
"""
