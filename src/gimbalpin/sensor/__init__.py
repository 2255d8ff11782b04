"""The camera as a sensor: what it sees and where it must look."""
