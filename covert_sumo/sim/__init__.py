"""SUMO layer: map pipeline (OSM -> SUMO net), routes, and the co-simulation loop."""
