"""Energy features, multi-rate alignment and the input plans of raw channels."""
