"""Metrics and reports comparing the OCP with the Exudyn replay."""
