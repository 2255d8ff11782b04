"""Meshcat visual checks (meshcat is part of the default install; imported only here).

:mod:`.geometry` and :mod:`.scene` are pure numpy (what is drawn, tested on its own);
:mod:`.meshcat_layer` sends it to meshcat; :mod:`.server` runs a loopback-only meshcat server;
:mod:`.browser` drives headless Chromium for screenshots. ``import gimbalpin`` does not import
this package.
"""
