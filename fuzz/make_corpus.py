#!/usr/bin/env python3
"""Writes the libFuzzer seed corpora in fuzz/corpus/<target>/ with numpy / pickle as producers.
Run with Debian's python3 (numpy, scipy): /usr/bin/python3 fuzz/make_corpus.py"""
import base64, collections, io, os, pickle, pickletools, struct, sys, types, zipfile, zlib
import numpy as np
import scipy.sparse as sp

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'corpus')
def out(target, name, data):
    d = os.path.join(root, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), 'wb') as f:
        f.write(data)

def npy_bytes(a, version=None):
    b = io.BytesIO()
    np.lib.format.write_array(b, a, version=version)
    return b.getvalue()

arrays = {
    'f4': np.arange(6, dtype='<f4').reshape(2, 3), 'f8': np.linspace(0, 1, 4), 'i8': np.array([-1, 2**40]),
    'u1': np.array([0, 255], dtype=np.uint8), 'b1': np.array([True, False]), 'be': np.arange(3, dtype='>i4'),
    'fortran': np.asfortranarray(np.arange(6.0).reshape(2, 3)), 'scalar': np.array(1.5), 'empty': np.zeros((0, 2)),
}
for k, a in arrays.items():
    out('npy', k + '.npy', npy_bytes(a))
out('npy', 'v2.npy', npy_bytes(arrays['f4'], (2, 0)))
out('npy', 'v3.npy', npy_bytes(arrays['f4'], (3, 0)))

for name, fn in [('stored.npz', np.savez), ('deflate.npz', np.savez_compressed)]:
    b = io.BytesIO()
    fn(b, a=arrays['f4'], b=arrays['be'], c=arrays['b1'])
    out('npz', name, b.getvalue())
b = io.BytesIO()
np.savez(b, x=arrays['u1'], o=np.array([None, 'x'], dtype=object))
out('npz', 'object.npz', b.getvalue())

chumpy = types.ModuleType('chumpy'); ch = types.ModuleType('chumpy.ch')
class Ch(object):
    def __init__(self, x): self.x = x; self._dirty_vars = set(['x'])
Ch.__module__ = 'chumpy.ch'; ch.Ch = Ch; chumpy.ch = ch
sys.modules['chumpy'] = chumpy; sys.modules['chumpy.ch'] = ch
obj = {'s': 'text', 'b': b'\x00\xff', 'i': -7, 'big': 2**40, 'f': 0.5, 'n': None, 't': True, 'l': [1, (2, 'x')],
       'set': {3}, 'od': collections.OrderedDict([('k', 1)]), 'a': arrays['f4'], 'be': arrays['be'],
       'fo': arrays['fortran'], 'sc': np.float32(2.5), 'shared': (arrays['u1'], arrays['u1'])}
for p in range(6):
    out('pickle', 'p%d.pkl' % p, pickle.dumps(obj, protocol=p))
out('pickle', 'sparse.pkl', pickle.dumps({'csc': sp.csc_matrix(np.eye(3)), 'csr': sp.csr_matrix(np.eye(2)),
                                          'coo': sp.coo_matrix(np.eye(2))}, protocol=2))
out('pickle', 'chumpy.pkl', pickle.dumps({'shapedirs': Ch(np.arange(4.0))}, protocol=2))
bufs = []
out('pickle', 'oob.pkl', pickle.dumps(np.arange(2, dtype='<f4'), protocol=5, buffer_callback=bufs.append))

ply_head = ('ply\nformat {}\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n'
            'property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\n'
            'property uchar blue\nproperty int label\nproperty float density\n'
            'element face 1\nproperty list uchar int vertex_indices\nend_header\n')
ascii_body = '0 0 0 0 0 1 255 0 0 1 0.5\n1 0 0 0 0 1 0 255 0 2 0.25\n0 1 0 0 0 1 0 0 255 3 1\n3 0 1 2\n'
out('ply', 'ascii.ply', (ply_head.format('ascii 1.0') + ascii_body).encode())
body = b''
for i, (x, y) in enumerate([(0, 0), (1, 0), (0, 1)]):
    body += struct.pack('<6f3Bif', x, y, 0, 0, 0, 1, 255, 0, 0, i, 0.5)
body += struct.pack('<B3i', 3, 0, 1, 2)
out('ply', 'binary.ply', ply_head.format('binary_little_endian 1.0').encode() + body)
out('ply', 'points.ply', b'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n'
                         b'property float z\nend_header\n0 0 0\n1 1 1\n')
out('ply', 'quad_be.ply', b'ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n'
    b'property double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n' +
    b''.join(struct.pack('>3d', *v) for v in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]) + struct.pack('>B4I', 4, 0, 1, 2, 3))

out('obj', 'tri.obj', b'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n')
out('obj', 'full.obj', b'mtllib m.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nvt 0 0\nvt 1 0\n'
                       b'vt 1 1\nvt 0 1\nvn 0 0 1\nusemtl a\nf 1/1/1 2/2/1 3/3/1 4/4/1\n')
out('obj', 'neg.obj', b'# comment\no thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\ns off\nf -3//-1 -2//-1 -1//-1\n')

# Protocol 4 and 5 pickles as SMPL-X parameter files are written (FRAME opcodes, MEMOIZE / BINGET
# for shared arrays, protocol-5 buffers in-band as BYTEARRAY8 and out-of-band via NEXT_BUFFER).
params = {'betas': np.linspace(-1, 1, 10, dtype=np.float32)[None], 'expression': np.zeros((1, 10), np.float32),
          'global_orient': np.array([[0.1, -0.2, 0.3]], np.float32), 'body_pose': np.zeros((1, 63), np.float32),
          'jaw_pose': np.zeros((1, 3), np.float32), 'left_hand_pose': np.full((1, 45), 0.01, np.float32),
          'right_hand_pose': np.full((1, 45), -0.01, np.float32), 'transl': np.array([[0, 1.2, 0]], np.float64),
          'gender': 'neutral', 'frame': 7}
params['leye_pose'] = params['reye_pose'] = params['jaw_pose']  # memo: one array, three keys
for p in (4, 5):
    data = pickle.dumps(params, protocol=p)
    assert any(op.name == 'FRAME' for op, _, _ in pickletools.genops(data)), 'expected FRAME opcodes'
    out('pickle', 'params_p%d.pkl' % p, data)
    out('pickle', 'params_p%d_optimized.pkl' % p, pickletools.optimize(data))
out('pickle', 'inband_p5.pkl', pickle.dumps({'buf': pickle.PickleBuffer(bytearray(b'\x01\x02\x03\x04')),
                                            'a': np.arange(3, dtype='<i2'), 'ro': pickle.PickleBuffer(b'ro')},
                                           protocol=5))
bufs = []
oob = pickle.dumps([np.arange(2, dtype='<f4'), np.zeros(0, '<f8'), np.arange(2, dtype='<f4')], protocol=5,
                   buffer_callback=bufs.append)
out('pickle', 'oob_three_p5.pkl', oob)  # the fuzz harness gives 8 bytes, then 0 bytes, out of band
out('pickle', 'memo_nested_p4.pkl', pickle.dumps({'l': [[1, 2]] * 3, 't': ((b'x',) * 2,) * 2}, protocol=4))

# ZIP64 npz members (zipfile force_zip64, as numpy writes them), STORED and DEFLATE.
for name, method in [('zip64_stored.npz', zipfile.ZIP_STORED), ('zip64_deflate.npz', zipfile.ZIP_DEFLATED)]:
    b = io.BytesIO()
    with zipfile.ZipFile(b, 'w', compression=method) as z:
        for k, a in [('betas', params['betas']), ('transl', params['transl']), ('b', arrays['b1'])]:
            with z.open(k + '.npy', 'w', force_zip64=True) as f:
                f.write(npy_bytes(a))
    out('npz', name, b.getvalue())

# Binary big-endian PLY with every vertex attribute the reader knows and a quad.
be_head = ('ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n'
           'property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n'
           'property uchar green\nproperty uchar blue\nproperty int label\nproperty float u\nproperty float v\n'
           'property short extra\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n')
be_body = b''.join(struct.pack('>6f3Bi2fh', x, y, 0, 0, 0, 1, 10, 20, 30, i, x, y, -i)
                   for i, (x, y) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]))
out('ply', 'attrs_be.ply', be_head.encode() + be_body + struct.pack('>B4i', 4, 0, 1, 2, 3))

# Images for fuzz_image: PNGs of every colour type (written here with zlib), two JPEGs (written
# once by stb_image_write, base64 below), a BMP.
def png(w, h, color_type, depth, rows):
    def chunk(t, d):
        return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
    raw = b''.join(b'\x00' + r for r in rows)
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, depth, color_type, 0, 0, 0)) +
            chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b''))
out('image', 'grey.png', png(4, 2, 0, 8, [bytes(range(4)), bytes(range(4, 8))]))
out('image', 'grey_alpha.png', png(2, 2, 4, 8, [b'\x10\xff\x20\x80', b'\x30\x00\x40\xff']))
out('image', 'rgb.png', png(2, 2, 2, 8, [bytes(range(6)), bytes(range(6, 12))]))
out('image', 'rgba16.png', png(1, 2, 6, 16, [bytes(range(8)), bytes(range(8, 16))]))
out('image', 'rgb8.jpg', base64.b64decode('/9j/4AAQSkZJRgABAQAAAQABAAD/2wCEAAMCAgMCAgMDAwMEAwMEBQgFBQQEBQoHBwYIDAoMDAsKCwsNDhIQDQ4RDgsLEBYQERMUFRUVDA8XGBYUGBIUFRQBAwQEBQQFCQUFCRQNCw0UFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFP/AABEIAAgACAMBIgACEQEDEQH/xAGiAAABBQEBAQEBAQAAAAAAAAAAAQIDBAUGBwgJCgsQAAIBAwMCBAMFBQQEAAABfQECAwAEEQUSITFBBhNRYQcicRQygZGhCCNCscEVUtHwJDNicoIJChYXGBkaJSYnKCkqNDU2Nzg5OkNERUZHSElKU1RVVldYWVpjZGVmZ2hpanN0dXZ3eHl6g4SFhoeIiYqSk5SVlpeYmZqio6Slpqeoqaqys7S1tre4ubrCw8TFxsfIycrS09TV1tfY2drh4uPk5ebn6Onq8fLz9PX29/j5+gEAAwEBAQEBAQEBAQAAAAAAAAECAwQFBgcICQoLEQACAQIEBAMEBwUEBAABAncAAQIDEQQFITEGEkFRB2FxEyIygQgUQpGhscEJIzNS8BVictEKFiQ04SXxFxgZGiYnKCkqNTY3ODk6Q0RFRkdISUpTVFVWV1hZWmNkZWZnaGlqc3R1dnd4eXqCg4SFhoeIiYqSk5SVlpeYmZqio6Slpqeoqaqys7S1tre4ubrCw8TFxsfIycrS09TV1tfY2dri4+Tl5ufo6ery8/T19vf4+fr/2gAMAwEAAhEDEQA/AItI+Kn3f3361r/8LU/6bfrXiWkfw1r1+o+HeVYb+waWn9WP6Op+A3BfL/u/5f5H/9k='))
out('image', 'grey.jpg', base64.b64decode('/9j/4AAQSkZJRgABAQAAAQABAAD/2wCEAAgGBgcGBQgHBwcJCQgKDBQNDAsLDBkSEw8UHRofHh0aHBwgJC4nICIsIxwcKDcpLDAxNDQ0Hyc5PTgyPC4zNDIBCQkJDAsMGA0NGDIhHCEyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMjIyMv/AABEIAAQAEAMBIgACEQEDEQH/xAGiAAABBQEBAQEBAQAAAAAAAAAAAQIDBAUGBwgJCgsQAAIBAwMCBAMFBQQEAAABfQECAwAEEQUSITFBBhNRYQcicRQygZGhCCNCscEVUtHwJDNicoIJChYXGBkaJSYnKCkqNDU2Nzg5OkNERUZHSElKU1RVVldYWVpjZGVmZ2hpanN0dXZ3eHl6g4SFhoeIiYqSk5SVlpeYmZqio6Slpqeoqaqys7S1tre4ubrCw8TFxsfIycrS09TV1tfY2drh4uPk5ebn6Onq8fLz9PX29/j5+gEAAwEBAQEBAQEBAQAAAAAAAAECAwQFBgcICQoLEQACAQIEBAMEBwUEBAABAncAAQIDEQQFITEGEkFRB2FxEyIygQgUQpGhscEJIzNS8BVictEKFiQ04SXxFxgZGiYnKCkqNTY3ODk6Q0RFRkdISUpTVFVWV1hZWmNkZWZnaGlqc3R1dnd4eXqCg4SFhoeIiYqSk5SVlpeYmZqio6Slpqeoqaqys7S1tre4ubrCw8TFxsfIycrS09TV1tfY2dri4+Tl5ufo6ery8/T19vf4+fr/2gAMAwEAAhEDEQA/AKtt4F0Dj/RP1H+FbNt4F0Dj/RP1H+FXLbtWxbdqAP/Z'))
bmp_px = b'\x00\x00\xff\x00\xff\x00\x00\x00' + b'\xff\x00\x00\xff\xff\xff\x00\x00'  # 2x2, rows padded to 4
out('image', 'tiny.bmp', b'BM' + struct.pack('<IHHI', 54 + len(bmp_px), 0, 0, 54) +
    struct.pack('<IiiHHIIiiII', 40, 2, 2, 1, 24, 0, len(bmp_px), 2835, 2835, 0, 0) + bmp_px)
print('corpus written to', root)
