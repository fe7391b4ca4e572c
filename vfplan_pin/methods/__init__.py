"""The planning methods (each named in :data:`vfplan_pin.registry.METHODS`) and the online loop."""
