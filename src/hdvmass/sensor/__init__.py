"""The virtual load sensor: streaming and batch mass estimation from a CAN log (see docs/virtual_load_sensor.md)."""
