"""Datasets of your own robot: the spec language (`schema`: a YAML file describing CSV logs) and the
loader that reads logs as a spec describes them (`loader`)."""
