"""Reading recorded stereo movies for authoring: any stimulus the presenter takes, as RGB eye frames.

    movie = open_movie("grasp-recording", catalog="stimuli/")        # a catalog id
    movie = open_movie("pal.mkv", layout="row-interleaved")            # or a manifest / a foreign movie
    movie.info.frame_count, movie.info.eye_size
    for left, right in movie.pairs(0, 100): ...                       # (H, W, 3) uint8, decoded ahead
    movie.gray(12, "left")                                             # a tracking frame source

The layouts' reading rules (which stream is which eye, how a stored frame splits) are the ones the
presenter uses too (`protocol.stimulus.split`); decoding is PyAV's. Errors are `MovieError`s.
"""

from authoring.media.reader import MovieError, MovieInfo, StereoMovie, open_movie

__all__ = ["MovieError", "MovieInfo", "StereoMovie", "open_movie"]
