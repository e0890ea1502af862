"""Recording meshcat scenes and writing them as standalone HTML files.

A meshcat scene is a tree of nodes, each holding at most one object, its
properties, its transform and an animation; the meshcat server keeps that
tree and replays it to every browser that connects. :class:`OfflineWindow`
keeps the same tree in-process (with meshcat's own :mod:`meshcat.servers.tree`)
so a scene can be built and exported with no server and no browser.

:func:`standalone_html` turns a list of encoded meshcat commands into one HTML
file that inlines meshcat's bundled viewer (``viewer/dist/main.min.js``) and
applies the commands *synchronously, in order, with animations last*.
meshcat 0.3.2's own ``Visualizer.static_html()`` also inlines the viewer, but
it emits the commands as independent ``fetch()`` promises (order not
guaranteed) and writes the root node's animation *before* the objects it
animates, so the animation binds to placeholder groups that are later
replaced and the exported replay does not move. Both problems are fixed here.
"""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

from ..errors import InputError

__all__ = ["OfflineWindow", "scene_commands", "standalone_html", "meshcat_viewer_js", "html_from_static"]

_MESHCAT_COMMANDS = {"set_object", "set_transform", "set_property", "set_animation", "delete"}


def meshcat_viewer_js() -> str:
    """Source of meshcat's bundled browser viewer (``main.min.js``, ~850 kB)."""
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


class OfflineWindow:
    """Drop-in for ``meshcat.visualizer.ViewerWindow`` that records instead of sending.

    It applies each command to a scene tree exactly as the meshcat server's
    ``handle_zmq`` does (set_object resets the node's properties, delete
    removes a subtree), so :meth:`commands` yields what a browser connecting
    to a server would receive.
    """

    zmq_url = None
    web_url = None
    server_proc = None

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        cmd = data["type"]
        if cmd not in _MESHCAT_COMMANDS:
            return  # e.g. capture_image: nothing to record
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        node = find_node(self.tree, path)
        if cmd == "set_transform":
            node.transform = blob
        elif cmd == "set_object":
            node.object = blob
            node.properties = []
        elif cmd == "set_property":
            node.properties.append(blob)
        elif cmd == "set_animation":
            node.animation = blob
        elif cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def commands(self) -> list[bytes]:
        """The encoded commands that rebuild the scene (animations last)."""
        return scene_commands(self.tree)

    # ViewerWindow API that has no meaning offline
    def open(self):  # pragma: no cover - nothing to open
        raise RuntimeError("an offline scene has no server to open; export it with export_html()")

    def get_image(self):
        raise RuntimeError("an offline scene cannot capture images; use a live viewer (serve=True)")

    def get_scene(self) -> str:
        return standalone_html(self.commands())

    def close(self) -> None:
        pass


def scene_commands(tree) -> list[bytes]:
    """Walk a meshcat scene tree into ordered commands: objects, properties, transforms, then animations."""
    body: list[bytes] = []
    animations: list[bytes] = []
    for node in walk(tree):
        if node.object is not None:
            body.append(node.object)
        body.extend(node.properties)
        if node.transform is not None:
            body.append(node.transform)
        if node.animation is not None:
            animations.append(node.animation)
    return body + animations


_FETCH = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)')


def html_from_static(static_html: str, title: str = "pnskit") -> str:
    """Rewrite meshcat's ``static_html()`` output into :func:`standalone_html` form.

    Extracts the base64 command blobs and re-emits them in order, with
    ``set_animation`` commands moved after all objects.
    """
    blobs = [base64.b64decode(b) for b in _FETCH.findall(static_html)]
    if not blobs and "MeshCat.Viewer" in static_html:
        raise RuntimeError(
            "could not find the scene commands in meshcat's static HTML (format of meshcat 0.3.2 expected); "
            "export from an offline viewer (ArmViewer(arm, serve=False)) instead"
        )
    body: list[bytes] = []
    animations: list[bytes] = []
    for blob in blobs:
        (animations if umsgpack.unpackb(blob).get("type") == "set_animation" else body).append(blob)
    return standalone_html(body + animations, title=title)


def standalone_html(commands: list[bytes], title: str = "pnskit", js: str | None = None) -> str:
    """A self-contained HTML page (no server, no network) that shows the scene.

    Args:
        commands: msgpack-encoded meshcat commands, applied in this order.
        title: page title.
        js: the viewer's JavaScript; default meshcat's bundled ``main.min.js``.
    """
    js = meshcat_viewer_js() if js is None else js
    if "</script" in js.lower():
        raise InputError("viewer JavaScript contains '</script' and cannot be inlined")
    encoded = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    safe_title = title.replace("&", "&amp;").replace("<", "&lt;")
    title_js = json.dumps(title).replace("</", "<\\/")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{safe_title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var pnskitCommands = [
{encoded}
];
for (var i = 0; i < pnskitCommands.length; i++) {{
  var raw = atob(pnskitCommands[i]);
  var bytes = new Uint8Array(raw.length);
  for (var k = 0; k < raw.length; k++) bytes[k] = raw.charCodeAt(k);
  viewer.handle_command_bytearray(bytes);
}}
document.title = {title_js};
window.pnskitSceneLoaded = pnskitCommands.length;
</script>
</body>
</html>
"""
