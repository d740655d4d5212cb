"""The project's own stand-ins for the ros2 command line where the PyPI wheels have none:
the ros2 shim, topic listing and echo, parameter and lifecycle clients, the bag writer
and reader, replay, baginfo."""
