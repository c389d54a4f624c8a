"""The spatial core: one IK over any robot model (planar base or free flyer, any arm)."""
