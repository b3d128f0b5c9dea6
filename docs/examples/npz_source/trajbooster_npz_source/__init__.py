"""Episodes stored as ``<root>/<episode_id>.npz`` (+ optional ``<episode_id>.mp4``)."""
