"""contactmip: contact-aware robot planning and control with mixed-integer optimisation.

Layers (imports point down): cli/viz -> footsteps, uav, lvis -> contact -> geometry -> mip.
"""
__version__ = "0.1.0"
