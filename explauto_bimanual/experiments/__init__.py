"""experiments of explauto-bimanual."""
