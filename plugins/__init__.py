"""Plugins shipped with mobile_ik: the car and unicycle platforms and the hyperbolic maps.

They are found exactly as a third-party plugin is: through the entry-point groups
``mobile_ik.platforms`` and ``mobile_ik.maps`` declared in ``pyproject.toml``.
"""
