#!/usr/bin/env python3
"""Writes the libFuzzer seed corpora in fuzz/corpus/<target>/ with numpy / pickle as producers.
Run with Debian's python3 (numpy, scipy): /usr/bin/python3 fuzz/make_corpus.py"""
import collections, io, os, pickle, struct, sys, types, zipfile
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
print('corpus written to', root)
