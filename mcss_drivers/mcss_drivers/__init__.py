"""Motion-card and tension-sensor drivers (wire-protocol codec + transport + node), object and obstacle trackers, and the fake rig hardware emulator."""
