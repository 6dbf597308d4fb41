"""Tele-op: the session that arbitrates robot and human control, input devices, recording."""
