"""sensorimotor_models of explauto-bimanual."""
