"""Names vulture cannot see used (``make lint`` runs ``vulture ctc vulture_whitelist.py --min-confidence 80``).

They are called by meshcat, tornado or Pinocchio, not by ctc: overrides of their classes' methods and
attributes their code reads.
"""

# ruff: noqa: B018  (each line names an attribute; vulture counts it as a use)
from types import SimpleNamespace

_ = SimpleNamespace()

_.check_origin  # tornado's WebSocketHandler calls it (ctc/viz/bridge.py)
_.make_app  # meshcat's ZMQWebSocketBridge calls it (ctc/viz/bridge.py)
_.send  # meshcat's scene tree and its zmq socket call it (ctc/viz/server.py)
_.websocket_pool  # read by meshcat's bridge code (ctc/viz/server.py)
_.forward_to_websockets  # called by meshcat's bridge code (ctc/viz/server.py)
_.get_scene  # called by meshcat's static_html (ctc/viz/server.py)
_.server_proc  # read by meshcat's Visualizer.window (ctc/viz/server.py)
_.loadViewerGeometryObject  # Pinocchio's MeshcatVisualizer calls it (ctc/viz/viewer.py)
_.meshScale  # read by Pinocchio's MeshcatVisualizer (ctc/viz/geometry.py)
