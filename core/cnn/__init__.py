"""Seed 002's CNN grasp rectangles: data, network, training, the rectangle metric and the planner.

Modules that need torch (``network``, ``model_io``, ``inference``, ``train``) are only
imported by the commands and the planner's first ``plan``; the others are numpy/OpenCV.
"""
