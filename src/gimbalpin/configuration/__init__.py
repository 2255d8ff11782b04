"""The configuration core: states in, the rig's joint values and rates (Pinocchio q, v) out."""
