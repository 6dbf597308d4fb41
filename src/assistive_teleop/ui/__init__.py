"""The browser application (viser): the MuJoCo scene, the forecast overlay and the operator controls."""
