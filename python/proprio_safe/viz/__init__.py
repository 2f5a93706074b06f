"""Plots, videos and scene renders."""
