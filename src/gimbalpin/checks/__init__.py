"""Values in and results out.

:mod:`.values` is the one validator of numbers (vectors, arrays, attitudes, points,
mappings); :mod:`.results` the one guard of results (an infinity or NaN about to be
written is an error naming the input); :mod:`.costs` bounds inputs by what they cost
before anything is allocated.
"""
