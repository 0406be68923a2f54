"""rgb_array frames, drawn with numpy from the geometry the env gives (``NativeEnv.frame_json``
in-process, GET /v1/sessions/{id}/frame remotely: the same numbers): the camera image (the
target's points and marks, the ball's contour, the desired image in green) and a scene view (the
arm, the camera frusta, the target)."""

import numpy as np

BACKGROUND = (24, 24, 28)
NOW = (240, 80, 60)
DESIRED = (70, 200, 90)
BALL = (230, 200, 60)
ARM = (150, 170, 220)
TABLE = (90, 90, 90)


class Canvas:
    """An RGB uint8 image with the few primitives the frames need, clipped at the border."""

    def __init__(self, width, height):
        self.pixels = np.empty((height, width, 3), dtype=np.uint8)
        self.pixels[:] = BACKGROUND
        self.h, self.w = height, width

    def dots(self, xs, ys, colour, radius=1):
        xs, ys = np.rint(np.asarray(xs)).astype(int), np.rint(np.asarray(ys)).astype(int)
        for dx in range(-radius, radius + 1):
            for dy in range(-radius, radius + 1):
                if dx * dx + dy * dy > radius * radius:
                    continue
                x, y = xs + dx, ys + dy
                ok = (x >= 0) & (x < self.w) & (y >= 0) & (y < self.h)
                self.pixels[y[ok], x[ok]] = colour

    def line(self, a, b, colour, width=1):
        n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)) + 1
        t = np.linspace(0.0, 1.0, n)
        self.dots(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), colour, width)

    def disc(self, centre, radius, colour):
        self.dots([centre[0]], [centre[1]], colour, int(radius))

    def ring(self, centre, radius, colour):
        self.cross(centre, radius, colour)
        t = np.linspace(0.0, 2 * np.pi, 64)
        self.dots(centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), colour)

    def cross(self, centre, size, colour):
        x, y = centre
        self.line((x - size, y), (x + size, y), colour, 0)
        self.line((x, y - size), (x, y + size), colour, 0)

    def ellipse(self, moments, colour, width=1):
        """The contour x^T N^-1 x = 4 of centred second-order moments N (the ball's image)."""
        gx, gy, n20, n11, n02 = moments
        n = np.array([[n20, n11], [n11, n02]])
        try:
            chol = np.linalg.cholesky(n)
        except np.linalg.LinAlgError:
            return
        t = np.linspace(0.0, 2 * np.pi, 360)
        pts = 2.0 * chol @ np.vstack([np.cos(t), np.sin(t)])
        self.dots(gx + pts[0], gy + pts[1], colour, width)


def camera_image(frame):
    """What the camera sees, in true pixels: the desired image in green, the current one in red."""
    c = Canvas(int(frame["width"]), int(frame["height"]))
    for view, colour, mark in ((frame["desired"], DESIRED, "ring"), (frame["now"], NOW, "disc")):
        if view["ball"] is not None:
            c.ellipse(view["ball"], DESIRED if mark == "ring" else BALL, 1)
        for p in view["points"]:
            if p is not None:
                (c.ring if mark == "ring" else c.disc)(p, 6 if mark == "ring" else 4, colour)
    return c.pixels


def _view_rotation(azimuth=np.radians(-130.0), elevation=np.radians(25.0)):
    """World to screen axes (right, up, towards the viewer) of an oblique orthographic view."""
    ca, sa, ce, se = np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation)
    right = np.array([-sa, ca, 0.0])
    up = np.array([-se * ca, -se * sa, ce])
    return np.vstack([right, up])


def _frustum(matrix, depth=0.08, half=(0.05, 0.037)):
    """The camera centre and the corners of its image plane at `depth`, in the world."""
    m = np.asarray(matrix).reshape(4, 4)
    corners = [(sx * half[0], sy * half[1], depth) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    world = [m[:3, :3] @ np.array(c) + m[:3, 3] for c in corners]
    return m[:3, 3], world


def scene_image(frame, size=480):
    """The scene from an oblique view: the arm, the table, the target, the camera and its goal."""
    c = Canvas(size, size)
    rot = _view_rotation()
    shapes = []  # (kind, world points, colour)
    cam, cam_corners = _frustum(frame["camera"])
    des, des_corners = _frustum(frame["desired_camera"])
    points = [np.array(p) for p in frame["target_points"]]
    links = [np.array(p) for p in frame["links"]]
    if links:
        # The arm ends at the camera.
        links.append(cam)
    everything = [cam, des, *cam_corners, *des_corners, *points, *links]
    if frame["ball"] is not None:
        ball = np.array(frame["ball"]["centre"])
        everything.append(ball)
    if frame["table_top"] is not None and links:
        z = frame["table_top"]
        base = links[0]
        table = [base + np.array([dx, dy, 0.0]) for dx, dy in ((-0.6, -0.6), (0.6, -0.6), (0.6, 0.6), (-0.6, 0.6))]
        table = [np.array([p[0], p[1], z]) for p in table]
        everything += table
        shapes.append(("polygon", table, TABLE))
    flat = np.array([rot @ p for p in everything])
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    scale = 0.85 * size / max(float((hi - lo).max()), 1e-6)
    mid = (lo + hi) / 2

    def screen(p):
        q = (rot @ p - mid) * scale
        return size / 2 + q[0], size / 2 - q[1]

    for _, poly, colour in shapes:
        for a, b in zip(poly, poly[1:] + poly[:1]):
            c.line(screen(a), screen(b), colour, 0)
    for a, b in zip(links, links[1:]):
        c.line(screen(a), screen(b), ARM, 2)
    for centre, corners, colour in ((des, des_corners, DESIRED), (cam, cam_corners, NOW)):
        for k, p in enumerate(corners):
            c.line(screen(centre), screen(p), colour, 0)
            c.line(screen(p), screen(corners[(k + 1) % 4]), colour, 0)
    if frame["ball"] is not None:
        c.disc(screen(ball), max(frame["ball"]["radius"] * scale, 2), BALL)
    for p in points:
        c.disc(screen(p), 3, (255, 255, 255))
    return c.pixels


def render(frame, view):
    return camera_image(frame) if view == "camera" else scene_image(frame)
