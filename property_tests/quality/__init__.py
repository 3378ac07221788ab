"""Quality tests: deliberately broken controllers that the property suite must catch."""
