# The actuator model scheduled by the transmission oil temperature on CAN (PT_TransStatus): the default since
# issue 10 (configs/default.yaml), so this file is an alias kept for the commands that name it.
# hil identify --sensor none --oil-temps-degC 20,80,120 --out DIR (20, 80, 120 degC; one file, the 80 degC model on top).
# The unscheduled model for comparison: --config configs/unscheduled-model.yaml (README "Oil temperature")
actuator_model_file: configs/actuator_model_scheduled.yaml
