"""Turning bytes into pings and back: message layouts, bags, XTF. No ROS runtime needed."""

__all__: list[str] = []
