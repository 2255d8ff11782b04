"""The rig's model: URDF (untrusted) to a Pinocchio model with named roles, configs, builders.

Modules: :mod:`.urdf_io` (safe reading of URDF files, mesh references), :mod:`.rig` (the
:class:`~gimbalpin.model.rig.Rig`), :mod:`.config` (TOML rig configs), :mod:`.build` (the
yourdfpy rig builder and gimbal attach). Nothing here solves a state: that is
:mod:`gimbalpin.configuration`.
"""
