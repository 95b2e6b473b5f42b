"""A real fieldbus behind the hardware interface: CANopen (CiA 301 / CiA 402) drives and load
cells, and simulated slaves on a bus (docs/CANOPEN.md)."""
