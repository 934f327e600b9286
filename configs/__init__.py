"""Experiment configs (ml_collections): `python run_generalist.py --config configs/se.py[:variant]`."""
