"""interest_models of explauto-bimanual."""
