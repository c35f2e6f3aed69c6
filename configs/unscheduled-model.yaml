# The unscheduled actuator model (the default before the oil-temperature schedule; the fixed reference model
# alone, no PT_TransStatus scheduling, no 'ref' column): the identified 80 degC Hammerstein model.
# Use: hil study paper --config configs/unscheduled-model.yaml --out DIR (README "Oil temperature")
actuator_model_file: configs/actuator_model.yaml
