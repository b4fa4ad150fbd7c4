"""Bags: record, play, inspect, repair and reprocess the graph's topics (tools layer)."""
