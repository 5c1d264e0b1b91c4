// One model in its own canvas: renderer, lights, a camera framed on the model's rest bounds, orbit controls.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

export class View {
  constructor(parent, model, name) {
    this.element = document.createElement('div');
    this.element.className = 'view';
    const label = document.createElement('div');
    label.className = 'name';
    label.textContent = name;
    parent.appendChild(this.element);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.element.append(this.renderer.domElement, label);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xffffff);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, 2, 3);
    this.scene.add(sun, model.scene);
    const box = new THREE.Box3().setFromObject(model.scene, true);
    const size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(size.x, size.y, size.z, 0.1);
    this.camera = new THREE.PerspectiveCamera(35, 1, radius / 100, radius * 100);
    this.camera.position.set(centre.x, centre.y, centre.z + 2.2 * radius);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.copy(centre);
    this.controls.update();
  }
  // A fixed camera (spa's render camera: eye, unit forward and up, vertical fov in degrees) and a
  // fixed canvas size in pixels, so a frame can be compared with spa's own render of it.
  setCamera({ eye, forward, up, fov }, width, height) {
    this.fixedSize = [width, height];
    this.renderer.setPixelRatio(1);
    this.renderer.setSize(width, height, false);
    Object.assign(this.element.style, { flex: 'none', width: `${width}px`, height: `${height}px` });
    this.camera.fov = fov;
    this.camera.aspect = width / height;
    this.camera.near = 0.01;
    this.camera.far = 100;
    this.camera.position.fromArray(eye);
    this.camera.up.fromArray(up);
    this.controls.target.set(eye[0] + forward[0], eye[1] + forward[1], eye[2] + forward[2]);
    this.camera.lookAt(this.controls.target);
    this.camera.updateProjectionMatrix();
    this.controls.enabled = false;
  }
  // Black, unlit avatar on the white background: its silhouette.
  setSilhouette(on) {
    this.silhouetteMaterial ??= new THREE.MeshBasicMaterial({ color: 0x000000, side: THREE.DoubleSide });
    this.scene.overrideMaterial = on ? this.silhouetteMaterial : null;
  }
  render() {
    if (this.fixedSize) return this.renderer.render(this.scene, this.camera);
    const { clientWidth: w, clientHeight: h } = this.element;
    if (w && h && (this.renderer.domElement.width !== Math.floor(w * window.devicePixelRatio))) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
    }
    this.renderer.render(this.scene, this.camera);
  }
}
