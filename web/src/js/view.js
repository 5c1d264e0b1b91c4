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
  render() {
    const { clientWidth: w, clientHeight: h } = this.element;
    if (w && h && (this.renderer.domElement.width !== Math.floor(w * window.devicePixelRatio))) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
    }
    this.renderer.render(this.scene, this.camera);
  }
}
