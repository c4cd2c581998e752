"""skidsteer: a pymunk sandbox for trajectory tracking on skid-steering robots."""
