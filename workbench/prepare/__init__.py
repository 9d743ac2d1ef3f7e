"""Preparing a face model: clean-up, target consistency, calibration (DFFD), photo targets."""
