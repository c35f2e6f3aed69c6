# The actuator model scheduled by the transmission oil temperature on CAN (PT_TransStatus):
# hil identify --sensor none --oil-temps-degC 20,80,120 --out DIR (20, 80, 120 degC; one file, the 80 degC model on top).
# Use: hil study paper --config configs/scheduled-model.yaml --out DIR (README "Oil temperature")
actuator_model_file: configs/actuator_model_scheduled.yaml
