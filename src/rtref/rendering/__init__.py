"""Rendering an image: the options (options.py), the camera samples (driver.py), the film
(film.py), adaptive antialiasing and the render entry (render.py) that picks the
integrator."""
