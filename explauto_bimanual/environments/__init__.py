"""environments of explauto-bimanual."""
