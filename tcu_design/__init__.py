"""Design-time code of the TCU (offline, scipy): identification of the actuator model, observer and Kalman
design, bound analysis. Its results reach the TCU only as files (``model.yaml``, the observer design file)
read into the plain records of :mod:`tcu_emulator`; nothing under ``tcu_emulator/`` imports this package."""
