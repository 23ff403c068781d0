"""Generator of the sample data (see sample_data/make_sample_data.py and docs/sample_data.md)."""
